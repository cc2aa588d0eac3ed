#!/usr/bin/python3
"""rostest of the world node (see world.test). Runs on sim time; waits on conditions with
timeouts, never on sleeps."""
import math
import os
import subprocess
import sys
import tempfile
import unittest

import rospy
import rostest
import roslib.packages
from geometry_msgs.msg import Pose2D, Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Image, LaserScan
from std_srvs.srv import Empty
from whereami.msg import Contacts
from whereami.srv import Teleport

from sim_helpers import WALL_TIMEOUT, Recorder, pose_of, relative, wait_sim_time


class WorldTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_world")
        cls.truth = Recorder("ground_truth", Odometry)
        cls.odom = Recorder("odom", Odometry)
        cls.scan = Recorder("scan", LaserScan)
        cls.image = Recorder("camera/image_raw", Image)
        cls.contacts = Recorder("contacts", Contacts)
        cls.cmd = rospy.Publisher("cmd_vel", Twist, queue_size=10)
        rospy.wait_for_service("world/teleport", timeout=WALL_TIMEOUT)
        cls.teleport = rospy.ServiceProxy("world/teleport", Teleport)
        cls.reset = rospy.ServiceProxy("world/reset_world", Empty)

    def drive(self, v, w, seconds):
        """Publish cmd_vel at 20 Hz of sim time for `seconds`, then stop."""
        end = rospy.Time.now().to_sec() + seconds
        t = Twist()
        t.linear.x, t.angular.z = v, w
        while rospy.Time.now().to_sec() < end:
            self.cmd.publish(t)
            wait_sim_time(rospy.Time.now().to_sec() + 0.05)
        self.cmd.publish(Twist())

    def test_1_rates_frames_and_camera(self):
        for rec, n in ((self.scan, 30), (self.odom, 150), (self.image, 20)):
            rec.wait_for(lambda m, n=n: len(m) >= n, "%d messages" % n)
        for rec, rate in ((self.scan, 10.0), (self.odom, 50.0), (self.image, 5.0)):
            stamps = [m.header.stamp.to_sec() for m in rec.msgs[-min(len(rec.msgs), 100):]]
            gaps = sorted(b - a for a, b in zip(stamps, stamps[1:]))
            median = gaps[len(gaps) // 2]
            self.assertGreater(median, 0.0)
            self.assertGreaterEqual(1.0 / median, rate * 0.999, rec.sub.name)
        scan = self.scan.latest()
        self.assertEqual(scan.header.frame_id, "laser_link")
        self.assertEqual(len(scan.ranges), 360)
        finite = [r for r in scan.ranges if math.isfinite(r)]
        self.assertGreater(len(finite), 100, "the arena's walls are in view")
        odom = self.odom.latest()
        self.assertEqual((odom.header.frame_id, odom.child_frame_id), ("odom", "base_footprint"))
        truth = self.truth.latest()
        self.assertEqual((truth.header.frame_id, truth.child_frame_id), ("map", "base_footprint"))
        img = self.image.latest()
        self.assertEqual((img.width, img.height, img.encoding), (320, 240, "rgb8"))
        data = bytearray(img.data)
        self.assertEqual(len(data), 320 * 240 * 3)
        mean = sum(data) / float(len(data))
        var = sum((b - mean) ** 2 for b in data[::7]) / len(data[::7])
        self.assertGreater(math.sqrt(var), 10.0, "the camera image is not uniform")

    def test_2_noise_free_odometry_follows_ground_truth(self):
        start_truth = self.truth.latest()
        stamp0 = start_truth.header.stamp
        self.drive(0.3, 0.0, 2.0)
        self.drive(0.25, 0.5, 2.0)
        last = self.truth.latest().header.stamp
        odom_by_stamp = {m.header.stamp: m for m in self.odom.msgs}
        t0 = pose_of(start_truth)
        o0 = pose_of(odom_by_stamp[stamp0])
        compared = 0
        worst = 0.0
        for m in self.truth.msgs:
            if m.header.stamp <= stamp0 or m.header.stamp > last or m.header.stamp not in odom_by_stamp:
                continue
            dt = relative(t0, pose_of(m))
            do = relative(o0, pose_of(odom_by_stamp[m.header.stamp]))
            worst = max(worst, math.hypot(dt[0] - do[0], dt[1] - do[1]))
            compared += 1
        self.assertGreater(compared, 100)
        moved = relative(t0, pose_of(self.truth.latest()))
        self.assertGreater(math.hypot(moved[0], moved[1]), 0.8, "the robot drove")
        self.assertLess(worst, 0.001, "odometry without noise equals ground truth to 1 mm")

    def test_3_a_wall_stops_the_robot(self):
        # West wall of the arena: its east face is at x = -2.925 between y = -4.5 and 0.
        self.teleport(Pose2D(-2.2, -2.0, math.pi))
        self.truth.wait_for(lambda m: abs(pose_of(m[-1])[0] + 2.2) < 1e-6, "the teleport")
        before = self.contacts.latest().collisions
        self.drive(0.4, 0.0, 4.0)
        x_stop = pose_of(self.truth.latest())[0]
        self.drive(0.4, 0.0, 1.0)  # keep pushing
        x_after = pose_of(self.truth.latest())[0]
        self.assertGreater(x_stop, -2.925, "not through the wall")
        self.assertLess(x_stop, -2.925 + 0.5, "drove up to the wall")
        self.assertAlmostEqual(x_after, x_stop, delta=0.01)
        c = self.contacts.wait_for(lambda m: m[-1].collisions > before, "a collision")
        self.assertEqual(c.touching, "wall")

    def test_4_teleport_moves_ground_truth_not_odometry(self):
        # The wheels must be at rest first, or odometry still moves while they spin down.
        self.cmd.publish(Twist())
        at_rest = self.odom.wait_for(
            lambda m: m[-1].twist.twist.linear.x == 0.0 and m[-1].twist.twist.angular.z == 0.0,
            "the wheels at rest")
        odom_before = pose_of(at_rest)
        self.assertTrue(self.teleport(Pose2D(1.5, 3.5, 0.5)).success)
        truth = self.truth.wait_for(
            lambda m: math.hypot(pose_of(m[-1])[0] - 1.5, pose_of(m[-1])[1] - 3.5) < 1e-6,
            "ground truth at the teleport target")
        odom_after = pose_of(self.odom.wait_for(
            lambda m: m[-1].header.stamp >= truth.header.stamp, "odometry after the teleport"))
        self.assertAlmostEqual(odom_after[0], odom_before[0], delta=0.01)
        self.assertAlmostEqual(odom_after[1], odom_before[1], delta=0.01)
        bad = self.teleport(Pose2D(float("nan"), 0.0, 0.0))
        self.assertFalse(bad.success)

    def test_5_reset_returns_to_spawn(self):
        # The reset publishes one contacts message of its own; it may arrive after the
        # ground truth and odometry that follow it, so wait for it rather than take the latest.
        with self.contacts.cond:
            n_before = len(self.contacts.msgs)
        self.reset()
        self.truth.wait_for(lambda m: math.hypot(pose_of(m[-1])[0] + 1.5,
                                                 pose_of(m[-1])[1] + 1.0) < 1e-6, "the spawn")
        o = self.odom.wait_for(lambda m: math.hypot(*pose_of(m[-1])[:2]) < 1e-6, "odom at zero")
        self.assertAlmostEqual(pose_of(o)[2], 0.0, places=6)
        self.contacts.wait_for(lambda m: len(m) > n_before, "the reset's contacts message")
        self.assertEqual(self.contacts.msgs[n_before].collisions, 0,
                         "the reset clears the collision count")

    def test_6_bad_world_exits_with_one_line(self):
        binary = roslib.packages.find_node("whereami", "world")[0]
        missing = os.path.join(tempfile.mkdtemp(), "nope.yaml")
        p = subprocess.run([binary, "_world:=" + missing, "__name:=bad_world"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           universal_newlines=True, timeout=WALL_TIMEOUT)
        self.assertEqual(p.returncode, 1)
        lines = p.stderr.strip().splitlines()
        self.assertEqual(len(lines), 1, p.stderr)
        self.assertIn(missing, lines[0])


if __name__ == "__main__":
    rostest.rosrun("whereami", "test_world", WorldTest, sys.argv)
