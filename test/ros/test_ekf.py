#!/usr/bin/python3
"""rostest of the EKF node in the world (see ekf.test), on sim time, with the MCL tests'
fixture. The mode picks the case set
(passed as --mode=...)
  laser      the EKF alone, laser and landmarks: tracking RMSE <= 0.05 m / 0.03 rad over 60 s,
             bad input survived (never a NaN out), a bad parameter exits, kidnapped -> lost
             within 5 s;
  landmarks  laser registration off (use_laser false), landmarks only: position error
             <= 0.15 m throughout a 60 s drive;
  beside     the EKF passive beside the MCL: tf has exactly one map -> odom publisher, the
             MCL, and the EKF still tracks."""
import math
import random
import subprocess
import sys

import rospy
import rostest
import roslib.packages
from sensor_msgs.msg import Image

from sim_helpers import WALL_TIMEOUT, pose_of, wait_sim_time
from test_mcl import MclFixture

NEAR = 0.25


class EkfFixture(MclFixture):
    NODE, POSE_TOPIC, SERVICES = "ekf", "ekf_pose", ()

    def assert_no_nan_published(self):
        for m in self.amcl_pose.msgs:
            p = m.pose.pose.position
            self.assertTrue(all(math.isfinite(v) for v in (p.x, p.y, m.pose.pose.orientation.z)))
            self.assertTrue(all(math.isfinite(v) for v in m.pose.covariance))


class EkfLaserTest(EkfFixture):
    def test_1_tracking_rmse_over_60_s(self):
        rmse, rmse_yaw, worst = self.track(60.0)
        rospy.loginfo("ekf tracking: rmse %.3f m %.3f rad, worst %.3f m", rmse, rmse_yaw, worst)
        self.assertLessEqual(rmse, 0.05, "position RMSE %.3f m" % rmse)
        self.assertLessEqual(rmse_yaw, 0.03, "yaw RMSE %.3f rad" % rmse_yaw)
        s = self.status.latest()
        self.assertEqual((s.localiser, s.state), ("ekf", "tracking"))
        self.assertGreater(s.updates, 400)
        self.assert_no_nan_published()

    def test_2_bad_input_is_survived(self):
        self.start_at_truth()
        stamp = self.truth.latest().header.stamp
        for ranges, frame in (([float("nan")] * 360, "laser_link"), ([], "laser_link"),
                              ([-1.0] * 360, "laser_link"), ([1.0] * 360, "no_such_frame")):
            self.bad_scan.publish(self.scan_msg(stamp, frame, ranges))
        mono = Image()
        mono.header.stamp, mono.header.frame_id = stamp, "camera_optical_frame"
        mono.width, mono.height, mono.step, mono.encoding = 4, 2, 4, "mono8"
        mono.data = bytes(8)
        pub = rospy.Publisher("camera/image_raw", Image, queue_size=2)
        wait_sim_time(rospy.Time.now().to_sec() + 0.5)  # the publisher connects
        pub.publish(mono)
        # A covariance that is not positive definite: rejected, the estimate kept.
        self.set_pose((3.0, 3.0, 0.0), var=(-1.0, 0.25, 0.07))
        self.driver.nearest_start()
        self.driver.drive(5.0)
        e = self.error_now()
        self.assertIsNotNone(e)
        self.assertLessEqual(e[0], NEAR)
        self.assertEqual(self.status.latest().state, "tracking")
        self.assert_no_nan_published()

    def test_3_bad_parameter_exits_with_one_line(self):
        binary = roslib.packages.find_node("whereami", "ekf")[0]
        p = subprocess.run([binary, "__name:=bad_ekf", "_scan_huber_delta:=-1.0"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           universal_newlines=True, timeout=WALL_TIMEOUT)
        self.assertEqual(p.returncode, 1, p.stderr)
        lines = p.stderr.strip().splitlines()
        self.assertEqual(len(lines), 1, p.stderr)
        self.assertIn("huber_delta", lines[0])

    def test_9_kidnapped_turns_lost_within_5_s(self):
        # Last: the EKF does not find its way back by itself.
        self.start_at_truth()
        self.assertEqual(self.status.latest().state, "tracking")
        target = self.kidnap_target(random.Random(2))
        self.teleport_to(target)
        t0 = rospy.Time.now().to_sec()
        lost = {"t": None}

        def check(now):
            s = self.status.latest()
            if lost["t"] is None and s.state == "lost":
                lost["t"] = now

        self.driver.nearest_start()
        self.driver.drive(6.0, check)
        self.assertIsNotNone(lost["t"], "still 'tracking' 6 s after the teleport")
        self.assertLessEqual(lost["t"] - t0, 5.0)
        self.assertFalse(self.status.latest().converged)
        self.assert_no_nan_published()

    @staticmethod
    def scan_msg(stamp, frame, ranges):
        from sensor_msgs.msg import LaserScan
        m = LaserScan()
        m.header.stamp, m.header.frame_id = stamp, frame
        m.angle_min, m.angle_max = -math.pi / 2, math.pi / 2
        m.angle_increment = math.pi / 359 if ranges else 0.0
        m.range_min, m.range_max = 0.1, 30.0
        m.ranges = ranges
        return m


class EkfLandmarksTest(EkfFixture):
    def test_1_landmarks_only_keep_within_15_cm(self):
        self.assertFalse(rospy.get_param("ekf/use_laser"))
        rmse, _, worst = self.track(60.0)
        s = self.status.latest()
        rospy.loginfo("ekf landmarks only: rmse %.3f m, worst %.3f m, position stddev %.3f m",
                      rmse, worst, s.position_stddev)
        self.assertLessEqual(worst, 0.15, "worst position error %.3f m" % worst)
        # The landmarks did the work: odometry alone (position_noise_density 1e-4 m^2/s for
        # 60 s) would have let the standard deviation grow past 7 cm.
        self.assertLess(s.position_stddev, 0.05)
        self.assertEqual(s.state, "tracking")
        self.assert_no_nan_published()


class EkfBesideTest(EkfFixture):
    def test_1_one_publisher_of_map_to_odom(self):
        # From the first map -> odom on (the MCL publishes once it has updated), over the next
        # hundred tf messages.
        def has_map_to_odom(m):
            return any(t.child_frame_id == "odom" for t in m.transforms)
        self.tf_msgs.wait_for(lambda m: any(has_map_to_odom(x) for x in m),
                              "a map -> odom transform")
        n = next(i for i, x in enumerate(self.tf_msgs.msgs) if has_map_to_odom(x))
        self.tf_msgs.wait_for(lambda m: len(m) > n + 100, "tf messages")
        publishers = set()
        for m in self.tf_msgs.msgs[n:]:
            for t in m.transforms:
                if t.child_frame_id == "odom":
                    publishers.add(m._connection_header["callerid"])
        self.assertEqual(publishers, {"/mcl"})
        self.assertFalse(rospy.get_param("ekf/publish_tf"))

    def test_2_the_ekf_tracks_beside_the_mcl(self):
        # The estimates are read from the topics here: tf carries only the MCL's.
        self.driver.nearest_start()
        self.driver.drive(20.0)
        truth = pose_of(self.truth.latest())
        ekf = self.status.latest()
        self.assertEqual(ekf.state, "tracking")
        self.assertLessEqual(math.hypot(ekf.pose.x - truth[0], ekf.pose.y - truth[1]), NEAR)


CASES = {"laser": EkfLaserTest, "landmarks": EkfLandmarksTest, "beside": EkfBesideTest}

if __name__ == "__main__":
    mode = next((a.split("=", 1)[1] for a in sys.argv if a.startswith("--mode=")), "laser")
    rostest.rosrun("whereami", "test_ekf_" + mode, CASES[mode], sys.argv)
