#!/usr/bin/python3
"""Repeatability of the world node (see world_repeat.test): the same seed twice gives the
same run bit for bit - ground truth, noisy odometry and noisy scans - and another seed gives
other noise on the same ground truth, so the seed is what the noise depends on."""
import struct
import sys
import threading
import unittest

import rospy
import rostest
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan
from whereami_tools.pace import wall

TIMEOUT = wall(60.0)
SCRIPT_END = 10.0  # s of sim time the script lasts


def odometry_key(msg):
    p, t = msg.pose.pose, msg.twist.twist
    return (p.position.x, p.position.y, p.orientation.z, p.orientation.w, t.linear.x,
            t.angular.z)


def scan_key(msg):
    # The ranges' bytes: bit-identical comparison, NaN and inf included.
    return struct.pack("<%df" % len(msg.ranges), *msg.ranges)


# One condition for every stream, so the test can wait on what they hold together.
COND = threading.Condition()


class Stream:
    """Messages of one topic by stamp (ns), reduced by `key`."""

    def __init__(self, topic, cls, key):
        self.by_stamp = {}
        self.key = key
        self.sub = rospy.Subscriber(topic, cls, self.cb, queue_size=100000)

    def cb(self, msg):
        with COND:
            self.by_stamp[msg.header.stamp.to_nsec()] = self.key(msg)
            COND.notify_all()


def common(streams):
    with COND:
        stamps = set(streams[0].by_stamp)
        for s in streams[1:]:
            stamps &= set(s.by_stamp)
    return sorted(stamps)


class RepeatTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_world_repeat")
        cls.truth = {k: Stream("/%s/ground_truth" % k, Odometry, odometry_key) for k in "abc"}
        cls.odom = {k: Stream("/%s/odom" % k, Odometry, odometry_key) for k in "abc"}
        cls.scan = {k: Stream("/%s/scan" % k, LaserScan, scan_key) for k in "abc"}
        # The worlds started at different wall times, so each is at another sim time when the
        # test subscribes: wait until the stamps they all published (each one's own sim time)
        # overlap for 6 s of sim time (50 Hz odometry and ground truth, 10 Hz scans) past the
        # script's end. The test may come after the script: the noise goes on at rest.
        end = int((SCRIPT_END + 1.0) * 1e9)

        def enough():
            for group, count in ((cls.truth, 300), (cls.odom, 300), (cls.scan, 60)):
                stamps = common(list(group.values()))
                if len(stamps) < count or stamps[-1] < end:
                    return False
            return True
        with COND:
            ok = COND.wait_for(enough, TIMEOUT)
        assert ok, "the three worlds' streams did not overlap enough in %.0f s" % TIMEOUT
        # Stop recording, so every test compares the same messages.
        for group in (cls.truth, cls.odom, cls.scan):
            for stream in group.values():
                stream.sub.unregister()

    def test_1_same_seed_same_ground_truth(self):
        a, b = self.truth["a"], self.truth["b"]
        stamps = common([a, b])
        self.assertGreater(len(stamps), 200)
        for s in stamps:
            self.assertEqual(a.by_stamp[s], b.by_stamp[s], "ground truth differs at %d ns" % s)
        self.assertTrue(any(abs(a.by_stamp[s][0]) > 0.5 for s in stamps),
                        "the script drove the robot")

    def test_2_same_seed_same_odometry_other_seed_other_odometry(self):
        a, b, c = self.odom["a"], self.odom["b"], self.odom["c"]
        stamps = common([a, b, c])
        self.assertGreater(len(stamps), 200)
        for s in stamps:
            self.assertEqual(a.by_stamp[s], b.by_stamp[s], "odometry differs at %d ns" % s)
        last = stamps[-1]
        self.assertNotEqual(a.by_stamp[last], c.by_stamp[last], "another seed, other noise")

    def test_3_same_seed_same_scans_other_seed_other_scans(self):
        a, b, c = self.scan["a"], self.scan["b"], self.scan["c"]
        stamps = common([a, b, c])
        self.assertGreater(len(stamps), 50)
        for s in stamps:
            self.assertEqual(a.by_stamp[s], b.by_stamp[s], "scan differs at %d ns" % s)
        # Every scan has hundreds of beams with 1 cm noise: another seed changes all of them.
        same = [s for s in stamps if a.by_stamp[s] == c.by_stamp[s]]
        self.assertEqual(same, [], "another seed gave the same scan")

    def test_4_other_seed_same_ground_truth(self):
        # The seed feeds the sensors' noise only, never the physics of an open-loop script:
        # so the differences in tests 2 and 3 come from the seed, not from another path.
        a, c = self.truth["a"], self.truth["c"]
        stamps = common([a, c])
        self.assertGreater(len(stamps), 200)
        for s in stamps:
            self.assertEqual(a.by_stamp[s], c.by_stamp[s], "ground truth differs at %d ns" % s)


if __name__ == "__main__":
    rostest.rosrun("whereami", "test_world_repeat", RepeatTest, sys.argv)
