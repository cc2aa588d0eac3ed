#!/usr/bin/python3
"""rostest of the navigation node's hard cases (see nav_trials.test), on sim time: an unmapped
box across the straight route is avoided without a touch; a goal in a closed room is aborted
within REFUSE_TIME s with a reason; a robot boxed in by an unmapped pen runs its recoveries in
their order and then aborts with the reason within BOXED_TIME s, never touching the pen."""
import math
import sys
import unittest

import actionlib
import rospy
import rostest
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import Pose2D
from move_base_msgs.msg import MoveBaseAction
from nav_msgs.msg import Odometry
from whereami.msg import Contacts, NavStatus
from whereami.srv import Teleport

from sim_helpers import WALL_TIMEOUT, Recorder, pose_of, wait_sim_time
from test_nav import goal_msg

GOAL_TIME = 60.0    # s of sim time across the room, round the box
REFUSE_TIME = 2.0   # s of sim time to abort a goal closed off in the map
BOXED_TIME = 120.0  # s of sim time for the whole recovery sequence and the abort
RECOVERIES = ["clear_costmaps", "rotate", "back_up", "clear_all_costmaps", "rotate"]


class NavTrials(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_nav_trials")
        cls.robot = rospy.get_param("~robot", "benchmark")
        cls.truth = Recorder("ground_truth", Odometry)
        cls.contacts = Recorder("contacts", Contacts)
        cls.status = Recorder("move_base/nav_status", NavStatus)
        cls.client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        assert cls.client.wait_for_server(rospy.Duration(WALL_TIMEOUT)), "no move_base action"
        rospy.wait_for_service("world/teleport", timeout=WALL_TIMEOUT)
        cls.teleport = rospy.ServiceProxy("world/teleport", Teleport)
        cls.truth.latest()
        cls.contacts.latest()
        wait_sim_time(rospy.Time.now().to_sec() + 2.0)

    def run_goal(self, x, y, yaw, timeout):
        t0 = rospy.Time.now().to_sec()
        self.client.send_goal(goal_msg(x, y, yaw))
        while rospy.Time.now().to_sec() < t0 + timeout:
            if self.client.wait_for_result(rospy.Duration(0.2)):
                break
        state = self.client.get_state()
        if state in (GoalStatus.PENDING, GoalStatus.ACTIVE):
            s = self.status.latest()
            self.client.cancel_goal()
            self.fail("goal (%.2f, %.2f) not done in %.0f s: move_base is %s (recovery '%s', "
                      "reason '%s')" % (x, y, timeout, s.state, s.recovery, s.reason))
        return state, self.client.get_goal_status_text(), rospy.Time.now().to_sec() - t0

    def test_1_unmapped_box_across_the_route_is_avoided(self):
        before = self.contacts.latest().collisions
        state, text, took = self.run_goal(7.0, 1.5, 0.0, GOAL_TIME)
        self.assertEqual(state, GoalStatus.SUCCEEDED, text)
        self.assertEqual(self.contacts.latest().collisions, before, "touched the box")
        x, y, _ = pose_of(self.truth.latest())
        self.assertLess(math.hypot(x - 7.0, y - 1.5), 0.10)
        print("test_nav_trials %s: round the unmapped box in %.1f s" % (self.robot, took))

    def test_2_goal_in_a_closed_room_is_aborted_at_once(self):
        state, text, took = self.run_goal(7.0, 4.9, 0.0, REFUSE_TIME + 3.0)
        self.assertEqual(state, GoalStatus.ABORTED)
        self.assertIn("closed off", text)
        self.assertLessEqual(took, REFUSE_TIME)

    def test_3_boxed_in_runs_the_recoveries_in_order_then_aborts(self):
        r = self.teleport(Pose2D(2.0, 4.5, 0.0))
        self.assertTrue(r.success, r.message)
        wait_sim_time(rospy.Time.now().to_sec() + 3.0)
        before = self.contacts.latest().collisions
        n = self.status.count()
        state, text, took = self.run_goal(1.0, 1.5, 0.0, BOXED_TIME)
        self.assertEqual(state, GoalStatus.ABORTED, text)
        self.assertIn("giving up", text)
        seen = []
        for s in self.status.msgs[n:]:
            if s.recovery and (not seen or seen[-1] != s.recovery):
                seen.append(s.recovery)
        self.assertEqual(seen, RECOVERIES, "recoveries seen: %s; reason: %s" % (seen, text))
        self.assertEqual(self.contacts.latest().collisions, before, "touched the pen")
        print("test_nav_trials %s: boxed in, aborted after %.1f s: %s" % (self.robot, took, text))


if __name__ == "__main__":
    rostest.rosrun("whereami", "test_nav_trials", NavTrials, sys.argv)
