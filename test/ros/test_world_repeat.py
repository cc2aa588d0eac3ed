#!/usr/bin/python3
"""Same seed twice gives the same ground-truth trajectory and the same noisy odometry; another
seed gives other noise (see world_repeat.test)."""
import sys
import threading
import unittest

import rospy
import rostest
from nav_msgs.msg import Odometry

TIMEOUT = 60.0
SCRIPT_END = 10.0  # s of sim time the script lasts


class Stream:
    def __init__(self, topic):
        self.by_stamp = {}
        self.cond = threading.Condition()
        self.sub = rospy.Subscriber(topic, Odometry, self.cb, queue_size=100000)

    def cb(self, msg):
        with self.cond:
            p = msg.pose.pose
            self.by_stamp[msg.header.stamp.to_nsec()] = (p.position.x, p.position.y,
                                                        p.orientation.z, p.orientation.w)
            self.cond.notify_all()

    def wait_until(self, t):
        with self.cond:
            ok = self.cond.wait_for(
                lambda: self.by_stamp and max(self.by_stamp) >= int(t * 1e9), TIMEOUT)
        assert ok, "%s did not reach %.1f s of sim time" % (self.sub.name, t)


class RepeatTest(unittest.TestCase):
    def test_same_seed_same_run(self):
        rospy.init_node("test_world_repeat")
        streams = {k: (Stream("/%s/ground_truth" % k), Stream("/%s/odom" % k)) for k in "abc"}
        for truth, odom in streams.values():
            truth.wait_until(SCRIPT_END + 1.0)
            odom.wait_until(SCRIPT_END + 1.0)
        (ta, oa), (tb, ob), (tc, oc) = streams["a"], streams["b"], streams["c"]
        common = sorted(set(ta.by_stamp) & set(tb.by_stamp))
        self.assertGreater(len(common), 200)
        moved = False
        for s in common:
            self.assertEqual(ta.by_stamp[s], tb.by_stamp[s], "ground truth differs at %d ns" % s)
            moved = moved or abs(ta.by_stamp[s][0]) > 0.5
        self.assertTrue(moved, "the script drove the robot")
        common_odom = sorted(set(oa.by_stamp) & set(ob.by_stamp) & set(oc.by_stamp))
        self.assertGreater(len(common_odom), 200)
        for s in common_odom:
            self.assertEqual(oa.by_stamp[s], ob.by_stamp[s], "odometry differs at %d ns" % s)
        last = common_odom[-1]
        self.assertNotEqual(oa.by_stamp[last], oc.by_stamp[last], "another seed, other noise")


if __name__ == "__main__":
    rostest.rosrun("whereami", "test_world_repeat", RepeatTest, sys.argv)
