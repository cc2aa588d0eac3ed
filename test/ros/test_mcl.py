#!/usr/bin/python3
"""rostest of the MCL node in the world (see mcl.test), on sim time. The robot drives a loop
through the arena's open middle by ground truth; the estimate is read from tf
(map -> base_footprint, as a user sees it) and compared with the ground truth at the same
stamp. Thresholds are the issue's: tracking RMSE <= 0.05 m / 0.03 rad over 60 s; the paper's
start converged within 5 s of motion; kidnapped and global recovery (0.25 m / 0.15 rad held
2 s) within 20 s and 30 s."""
import bisect
import math
import random
import subprocess
import sys
import unittest

import dynamic_reconfigure.client
import rospy
import rostest
import roslib.packages
import tf2_ros
from geometry_msgs.msg import Pose2D, PoseWithCovarianceStamped, Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan
from std_srvs.srv import Empty
from tf2_msgs.msg import TFMessage
from whereami.msg import LocaliserStatus
from whereami.srv import Teleport

from sim_helpers import (WALL_TIMEOUT, Recorder, WaypointDriver, angle_diff, pose_of, yaw_of,
                         wait_sim_time)

ARENA_LOOP = [(-1.2, -0.7), (2.6, -0.7), (2.6, 0.5), (-1.2, 0.5)]  # clear of every solid
NEAR, NEAR_YAW, HOLD = 0.25, 0.15, 2.0


def without_kidnap_cases(cls, argv):
    """mcl.test kidnap:=false passes --no-kidnap: the kidnap cases are then not part of the
    suite at all (a skipped case would be counted as passed)."""
    if "--no-kidnap" in argv:
        for name in [n for n in dir(cls) if n.startswith("test_") and "kidnap" in n]:
            delattr(cls, name)
    return cls


class MclFixture(unittest.TestCase):
    """The robot, its ground truth, the localiser's outputs and services; ~loop (a list of
    [x, y] waypoints through open space, default the arena's) is the path it drives. The MCL's
    by default; a subclass names another localiser's node, pose topic and services."""
    NODE, POSE_TOPIC = "mcl", "amcl_pose"
    SERVICES = ("global_localization", "request_nomotion_update")

    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_" + cls.NODE)
        cls.loop = [tuple(p) for p in rospy.get_param("~loop", ARENA_LOOP)]
        cls.truth = Recorder("ground_truth", Odometry)
        cls.status = Recorder(cls.NODE + "/status", LocaliserStatus)
        cls.amcl_pose = Recorder(cls.POSE_TOPIC, PoseWithCovarianceStamped)
        cls.tf_msgs = Recorder("tf", TFMessage)
        cls.cmd = rospy.Publisher("cmd_vel", Twist, queue_size=10)
        cls.initialpose = rospy.Publisher("initialpose", PoseWithCovarianceStamped, queue_size=1,
                                          latch=True)
        cls.bad_scan = rospy.Publisher("scan", LaserScan, queue_size=10)
        cls.buffer = tf2_ros.Buffer(rospy.Duration(30.0))
        cls.listener = tf2_ros.TransformListener(cls.buffer)
        for srv in ("world/teleport",) + cls.SERVICES:
            rospy.wait_for_service(srv, timeout=WALL_TIMEOUT)
        cls.teleport = rospy.ServiceProxy("world/teleport", Teleport)
        cls.global_localization = rospy.ServiceProxy("global_localization", Empty)
        cls.nomotion = rospy.ServiceProxy("request_nomotion_update", Empty)
        cls.driver = WaypointDriver(cls.truth, cls.cmd, cls.loop)
        cls.truth.latest()

    # -- helpers ---------------------------------------------------------------------------
    def estimate_at(self, stamp):
        """The estimate of map -> base_footprint at `stamp` from tf, or None."""
        try:
            t = self.buffer.lookup_transform("map", "base_footprint", stamp, rospy.Duration(0.5))
        except (tf2_ros.LookupException, tf2_ros.ExtrapolationException,
                tf2_ros.ConnectivityException):
            return None
        return (t.transform.translation.x, t.transform.translation.y, yaw_of(t.transform.rotation))

    def error_now(self):
        truth = self.truth.latest()
        est = self.estimate_at(truth.header.stamp)
        if est is None:
            return None
        x, y, yaw = pose_of(truth)
        return math.hypot(est[0] - x, est[1] - y), abs(angle_diff(est[2], yaw))

    def drive_until_localised(self, limit):
        """Drive for up to `limit` s; the sim time from now until the estimate came within
        NEAR / NEAR_YAW and stayed there HOLD s, or None."""
        start = rospy.Time.now().to_sec()
        state = {"since": None, "done": None}

        def check(now):
            if state["done"] is not None:
                return
            e = self.error_now()
            if e is not None and e[0] <= NEAR and e[1] <= NEAR_YAW:
                if state["since"] is None:
                    state["since"] = now
                elif now - state["since"] >= HOLD:
                    state["done"] = state["since"] - start
            else:
                state["since"] = None

        self.driver.nearest_start()
        end = start + limit + HOLD + 0.5
        while state["done"] is None and rospy.Time.now().to_sec() < end:
            self.driver.drive(1.0, check)
        return state["done"]

    def truth_at(self, stamp):
        """The ground-truth pose at `stamp` (the recorded message nearest to it)."""
        with self.truth.cond:
            msgs = list(self.truth.msgs)
        t = stamp.to_sec()
        i = bisect.bisect_left([m.header.stamp.to_sec() for m in msgs], t)
        near = [m for m in msgs[max(0, i - 1):i + 1]]
        return pose_of(min(near, key=lambda m: abs(m.header.stamp.to_sec() - t)))

    def start_at_truth(self):
        """Give the localiser the true pose; return once it reports a pose that matches the
        truth at the report's own stamp. (Compared with the truth of the moment instead, a
        report that arrives late while the robot still coasts would never match, and a
        stopped robot sends no further report.)"""
        t_set = rospy.Time.now().to_sec()
        n, pose = self.set_pose_to_truth()

        def there(m):
            if len(m) <= n:
                return False
            x, y, _ = self.truth_at(m[-1].header.stamp)
            return math.hypot(m[-1].pose.x - x, m[-1].pose.y - y) < 0.05
        try:
            self.status.wait_for(there, "the status after the initial pose")
        except AssertionError as e:
            # Say what the localiser did report, so a failure can be told apart.
            with self.status.cond:
                after = list(self.status.msgs[n:])
            told = ["t %.2f (%.3f, %.3f) truth (%.3f, %.3f) conv %s" % (
                (m.header.stamp.to_sec(), m.pose.x, m.pose.y)
                + self.truth_at(m.header.stamp)[:2] + (m.converged,)) for m in after[-5:]]
            raise AssertionError("%s; set (%.3f, %.3f) at sim %.2f; %d status since: %s" % (
                e, pose[0], pose[1], t_set, len(after), "; ".join(told) or "none"))

    def track(self, seconds):
        """Drive the loop from the true pose; position/yaw RMSE and worst error, samples."""
        self.start_at_truth()
        sq = {"p": 0.0, "a": 0.0, "n": 0, "worst": 0.0, "tries": 0}

        def check(now):
            sq["tries"] += 1
            e = self.error_now()
            if e is None:
                return
            sq["p"] += e[0] ** 2
            sq["a"] += e[1] ** 2
            sq["n"] += 1
            sq["worst"] = max(sq["worst"], e[0])

        self.driver.nearest_start()
        self.driver.drive(seconds, check)
        # The estimate was on tf nearly every time the test looked (how often a loaded machine
        # looks in 60 s varies; the share that found no estimate does not).
        self.assertGreater(sq["tries"], 20)
        self.assertGreaterEqual(sq["n"], 0.9 * sq["tries"],
                                "no estimate on tf in %d of %d looks" % (sq["tries"] - sq["n"],
                                                                        sq["tries"]))
        return (math.sqrt(sq["p"] / sq["n"]), math.sqrt(sq["a"] / sq["n"]), sq["worst"])

    def set_pose(self, pose, var=(0.0004, 0.0004, 0.0004), stamp=None):
        """initialpose at `pose`, as of `stamp` (default: now, as rviz sends it)."""
        m = PoseWithCovarianceStamped()
        m.header.frame_id = "map"
        if stamp is not None:
            m.header.stamp = stamp
        m.pose.pose.position.x, m.pose.pose.position.y = pose[0], pose[1]
        m.pose.pose.orientation.z, m.pose.pose.orientation.w = math.sin(pose[2] / 2), math.cos(pose[2] / 2)
        m.pose.covariance[0], m.pose.covariance[7], m.pose.covariance[35] = var
        n = self.status.count()
        self.initialpose.publish(m)
        return n

    def set_pose_to_truth(self):
        """initialpose at the latest ground truth, stamped with its time: the localiser
        carries it forward to now by odometry (the truth a subscriber holds may be a few
        steps old while the robot still coasts). Returns (status count before, pose)."""
        truth = self.truth.latest()
        return self.set_pose(pose_of(truth), stamp=truth.header.stamp), pose_of(truth)

    def loop_point(self, u):
        """The point at fraction u in [0, 1) along the closed loop, and the loop's heading."""
        segs = list(zip(self.loop, self.loop[1:] + self.loop[:1]))
        lengths = [math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in segs]
        d = (u % 1.0) * sum(lengths)
        for (a, b), l in zip(segs, lengths):
            if d <= l:
                f = d / l if l > 0 else 0.0
                return (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]),
                        math.atan2(b[1] - a[1], b[0] - a[0]))
            d -= l
        return (self.loop[0][0], self.loop[0][1], 0.0)

    def kidnap_target(self, rng):
        """A random pose on the loop at least 2 m from the robot."""
        x, y, _ = pose_of(self.truth.latest())
        while True:
            p = self.loop_point(rng.random())
            if math.hypot(p[0] - x, p[1] - y) >= 2.0:
                return (p[0], p[1], angle_diff(p[2] + rng.uniform(-0.5, 0.5), 0.0))

    def teleport_to(self, target):
        self.assertTrue(self.teleport(Pose2D(*target)).success)
        self.truth.wait_for(lambda m: math.hypot(pose_of(m[-1])[0] - target[0],
                                                 pose_of(m[-1])[1] - target[1]) < 0.05,
                            "the teleport")


class MclTest(MclFixture):
    def test_1_paper_start_converges_within_5_s_of_motion(self):
        # The launch gives no spawn pose: the robot spawned where the world file says, and the
        # node started there (initial_pose_world) with amcl's default covariance.
        motion = rospy.Time.now().to_sec()
        converged = {"t": None}

        def check(now):
            s = self.status.msgs[-1] if self.status.msgs else None
            e = self.error_now()
            if converged["t"] is None and s is not None and s.converged and e and \
                    e[0] <= NEAR and e[1] <= NEAR_YAW:
                converged["t"] = now

        self.driver.nearest_start()
        self.driver.drive(8.0, check)
        self.assertIsNotNone(converged["t"], "not converged in 8 s")
        self.assertLessEqual(converged["t"] - motion, 5.0)
        s = self.status.latest()
        self.assertLess(s.particles, 5000, "KLD sampling shrank the set")
        self.assertEqual(s.localiser, "mcl")

    def test_2_tracking_rmse_over_60_s(self):
        rmse, rmse_yaw, worst = self.track(60.0)
        rospy.loginfo("tracking: rmse %.3f m %.3f rad, worst %.3f m", rmse, rmse_yaw, worst)
        self.assertLessEqual(rmse, 0.05, "position RMSE %.3f m" % rmse)
        self.assertLessEqual(rmse_yaw, 0.03, "yaw RMSE %.3f rad" % rmse_yaw)

    def test_3_kidnapped_recovers_within_20_s(self):
        # Localised and driving for a while first, as in the trials: the recovery's averages
        # need some updates after an initial pose to know what "well localised" looks like
        # (docs/mcl.md, Known gaps), and this test must not lean on the one before.
        self.start_at_truth()
        self.driver.nearest_start()
        self.driver.drive(3.0)
        self.teleport_to(self.kidnap_target(random.Random(1)))
        took = self.drive_until_localised(20.0)
        self.assertIsNotNone(took, "not recovered within 20 s")
        self.assertLessEqual(took, 20.0)

    def test_4_global_localization_within_30_s(self):
        n = self.status.count()
        self.global_localization()
        s = self.status.wait_for(lambda m: len(m) > n, "the status after global localisation")
        took = self.drive_until_localised(30.0)
        self.assertIsNotNone(took, "not localised within 30 s")
        self.assertLessEqual(took, 30.0)

    def test_5_bad_input_is_survived(self):
        # Start from a known pose, so this test does not depend on the ones before it.
        n, _ = self.set_pose_to_truth()
        self.status.wait_for(lambda m: len(m) > n, "the status after the initial pose")
        before = self.status.latest()
        stamp = self.truth.latest().header.stamp
        for ranges, frame in (([float("nan")] * 360, "laser_link"), ([], "laser_link"),
                              ([-1.0] * 360, "laser_link"), ([1.0] * 360, "no_such_frame")):
            m = LaserScan()
            m.header.stamp, m.header.frame_id = stamp, frame
            m.angle_min, m.angle_max = -math.pi / 2, math.pi / 2
            m.angle_increment = math.pi / 359 if ranges else 0.0
            m.range_min, m.range_max = 0.1, 30.0
            m.ranges = ranges
            self.bad_scan.publish(m)
        # A covariance that is not positive semi-definite, and a pose off the map: rejected.
        self.set_pose((0.0, 0.0, 0.0), var=(-1.0, 0.25, 0.07))
        self.set_pose((500.0, 0.0, 0.0))
        # Still localised, still updating: a no-motion update runs without moving.
        n = self.status.count()
        self.nomotion()
        s = self.status.wait_for(lambda m: len(m) > n, "the no-motion update")
        self.assertGreater(s.updates, before.updates)
        e = self.error_now()
        self.assertIsNotNone(e)
        self.assertLessEqual(e[0], NEAR)

    def test_6_reconfigure_applies_and_rejects(self):
        client = dynamic_reconfigure.client.Client("mcl", timeout=WALL_TIMEOUT)
        cfg = client.update_configuration({"max_particles": 3000})
        self.assertEqual(cfg["max_particles"], 3000)
        cfg = client.update_configuration({"kld_err": -1.0})  # invalid: the old value stays
        self.assertAlmostEqual(cfg["kld_err"], 0.01)
        client.update_configuration({"max_particles": 5000})

    def test_7_one_publisher_of_map_to_odom(self):
        n = self.tf_msgs.count()
        self.tf_msgs.wait_for(lambda m: len(m) > n + 50, "tf messages")
        publishers = set()
        for m in self.tf_msgs.msgs[n:]:
            for t in m.transforms:
                if t.child_frame_id == "odom":
                    publishers.add(m._connection_header["callerid"])
                    self.assertEqual(t.header.frame_id, "map")
        self.assertEqual(publishers, {"/mcl"})

    def test_9_the_estimate_is_saved_for_a_restart(self):
        # save_pose_rate 0.5 Hz: stopped for 2.5 s, ~initial_pose_* hold where the robot is.
        self.driver.nearest_start()
        self.driver.drive(3.0)  # ends with a stop
        wait_sim_time(rospy.Time.now().to_sec() + 2.5)
        x, y, yaw = pose_of(self.truth.latest())
        saved = (rospy.get_param("mcl/initial_pose_x"), rospy.get_param("mcl/initial_pose_y"),
                 rospy.get_param("mcl/initial_pose_a"))
        self.assertLessEqual(math.hypot(saved[0] - x, saved[1] - y), NEAR, saved)
        self.assertLessEqual(abs(angle_diff(saved[2], yaw)), NEAR_YAW, saved)
        self.assertGreater(rospy.get_param("mcl/initial_cov_xx"), 0.0)

    def test_8_bad_parameter_exits_with_one_line(self):
        binary = roslib.packages.find_node("whereami", "mcl")[0]
        p = subprocess.run([binary, "__name:=bad_mcl", "_kld_err:=-1.0"], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, universal_newlines=True, timeout=WALL_TIMEOUT)
        self.assertEqual(p.returncode, 1, p.stderr)
        lines = p.stderr.strip().splitlines()
        self.assertEqual(len(lines), 1, p.stderr)
        self.assertIn("kld_err", lines[0])


if __name__ == "__main__":
    rostest.rosrun("whereami", "test_mcl", without_kidnap_cases(MclTest, sys.argv), sys.argv)
