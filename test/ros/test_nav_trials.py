#!/usr/bin/python3
"""rostest of the navigation node's hard cases (see nav_trials.test), on sim time: an unmapped
box across the straight route is avoided without a touch; a goal in a closed room is aborted
within REFUSE_TIME s with a reason; a robot boxed in by an unmapped pen runs its recoveries in
their order and then aborts with the reason within BOXED_TIME s, never touching the pen; the map
replaced at run time: a broken one is refused and said on /rosout, a goal the new map walls in is
aborted as closed off, and the old map back makes it reachable again."""
import copy
import math
import sys
import unittest

import actionlib
import rospy
import rostest
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import Pose2D
from move_base_msgs.msg import MoveBaseAction
from nav_msgs.msg import OccupancyGrid, Odometry
from rosgraph_msgs.msg import Log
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
        cls.map = Recorder("map", OccupancyGrid)
        cls.rosout = Recorder("/rosout", Log)
        cls.map_pub = rospy.Publisher("map", OccupancyGrid, queue_size=1, latch=True)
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

    def test_4_map_replaced_at_run_time(self):
        r = self.teleport(Pose2D(1.0, 1.5, 0.0))
        self.assertTrue(r.success, r.message)
        wait_sim_time(rospy.Time.now().to_sec() + 2.0)
        served = copy.deepcopy(self.map.latest())
        # A broken map (fewer cells than its size says): refused, said, the node goes on.
        broken = copy.deepcopy(served)
        broken.data = broken.data[: len(broken.data) // 2]
        n = self.rosout.count()
        self.map_pub.publish(broken)
        said = self.rosout.wait_for(
            lambda m: any(x.name.endswith("move_base") and "map rejected" in x.msg
                          for x in m[n:]), "move_base refusing the broken map")
        self.assertEqual(said.level, Log.ERROR, said.msg)
        # A map in which the goal is walled in (a ring of 0.5 m radius round it): closed off.
        gx, gy = 3.0, 2.8
        walled = copy.deepcopy(served)
        res, ox, oy = walled.info.resolution, walled.info.origin.position.x, \
            walled.info.origin.position.y
        cells = list(walled.data)
        for row in range(walled.info.height):
            for col in range(walled.info.width):
                d = math.hypot(ox + (col + 0.5) * res - gx, oy + (row + 0.5) * res - gy)
                if 0.45 <= d <= 0.55:
                    cells[row * walled.info.width + col] = 100
        walled.data = cells
        self.map_pub.publish(walled)
        wait_sim_time(rospy.Time.now().to_sec() + 1.0)
        state, text, _ = self.run_goal(gx, gy, 0.0, REFUSE_TIME + 3.0)
        self.assertEqual(state, GoalStatus.ABORTED, text)
        self.assertIn("closed off", text)
        # The served map back: the same goal is reached.
        self.map_pub.publish(served)
        wait_sim_time(rospy.Time.now().to_sec() + 1.0)
        state, text, took = self.run_goal(gx, gy, 0.0, GOAL_TIME)
        self.assertEqual(state, GoalStatus.SUCCEEDED, text)
        x, y, _ = pose_of(self.truth.latest())
        self.assertLess(math.hypot(x - gx, y - gy), 0.10)
        print("test_nav_trials %s: map replaced: broken refused, walled-in goal aborted, "
              "reached on the old map in %.1f s" % (self.robot, took))


if __name__ == "__main__":
    rostest.rosrun("whereami", "test_nav_trials", NavTrials, sys.argv)
