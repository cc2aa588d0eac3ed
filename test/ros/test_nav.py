#!/usr/bin/python3
"""rostest of the navigation node (move_base) in the world with the MCL (see nav.test), on sim
time, through the interfaces any move_base client uses: actionlib's SimpleActionClient,
move_base_simple/goal, make_plan, clear_costmaps. Ground truth judges where the robot
stopped; the world's contacts count every touch.

Bounds (docs/nav.md): a goal across the arena is reached within GOAL_TIME s of sim time; a
refused goal is answered within REFUSE_TIME s; the robot stops within the goal tolerances by
the localiser, and within TRUTH_XY / TRUTH_YAW of the goal by ground truth (a goal in ~goals
may carry its own position bound, where the localiser is known to be off: docs/nav.md)."""
import math
import sys
import unittest

import actionlib
import rospy
import rostest
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import PoseStamped
from move_base_msgs.msg import MoveBaseAction, MoveBaseActionResult, MoveBaseGoal
from nav_msgs.msg import OccupancyGrid, Odometry
from nav_msgs.srv import GetPlan
from std_srvs.srv import Empty
from whereami.msg import Contacts, NavStatus

from sim_helpers import WALL_TIMEOUT, Recorder, angle_diff, pose_of, wait_sim_time

GOAL_TIME = 60.0      # s of sim time for a goal across the arena (amcl + move_base: 20-31 s)
REFUSE_TIME = 2.0     # s of sim time to refuse a bad goal
# Where the robot stops by ground truth: within the goal tolerances (0.05 m, 0.05 rad) by the
# MCL, plus the MCL's own error at rest (0.002-0.008 m measured); the turn aims at 0.4 of the
# yaw tolerance and the goal is declared at rest. A goal in ~goals may carry its own bound.
TRUTH_XY = 0.06       # m
TRUTH_YAW = 0.06      # rad
STATE_NAMES = {v: k for k, v in GoalStatus.__dict__.items() if isinstance(v, int)}


def goal_msg(x, y, yaw, frame="map", q=None):
    g = MoveBaseGoal()
    g.target_pose.header.frame_id = frame
    g.target_pose.header.stamp = rospy.Time.now()
    g.target_pose.pose.position.x = x
    g.target_pose.pose.position.y = y
    o = g.target_pose.pose.orientation
    o.x, o.y, o.z, o.w = q if q is not None else (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
    return g


class NavTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_nav")
        cls.robot = rospy.get_param("~robot", "benchmark")
        cls.goals = [tuple(g) for g in rospy.get_param("~goals")]
        cls.truth = Recorder("ground_truth", Odometry)
        cls.contacts = Recorder("contacts", Contacts)
        cls.status = Recorder("move_base/nav_status", NavStatus)
        cls.results = Recorder("move_base/result", MoveBaseActionResult)
        cls.costmap = Recorder("move_base/global_costmap/costmap", OccupancyGrid)
        cls.simple_goal = rospy.Publisher("move_base_simple/goal", PoseStamped, queue_size=1,
                                          latch=True)
        cls.client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        assert cls.client.wait_for_server(rospy.Duration(WALL_TIMEOUT)), "no move_base action"
        for srv in ("move_base/make_plan", "move_base/clear_costmaps"):
            rospy.wait_for_service(srv, timeout=WALL_TIMEOUT)
        cls.make_plan = rospy.ServiceProxy("move_base/make_plan", GetPlan)
        cls.clear = rospy.ServiceProxy("move_base/clear_costmaps", Empty)
        cls.truth.latest()
        cls.contacts.latest()
        cls.costmap.latest()
        # The MCL starts from the paper's spread around the spawn: let it settle on the spot
        # as the paper's robots did, then go.
        wait_sim_time(rospy.Time.now().to_sec() + 2.0)

    # -- helpers ---------------------------------------------------------------------------
    def collisions(self):
        return self.contacts.latest().collisions

    def touches_since(self, n):
        """Touches in the contacts messages from the n-th on: onsets less than a second after
        the last contact ended are one touch (the world counts each onset, and a robot braking
        against what it hit flickers in and out of contact)."""
        touches, last_end, was = 0, -1e9, False
        for m in self.contacts.msgs[n:]:
            t = m.header.stamp.to_sec()
            if m.in_contact and not was and t - last_end > 1.0:
                touches += 1
            if was and not m.in_contact:
                last_end = t
            was = m.in_contact
        return touches

    def last_status(self):
        return self.status.latest()

    def go(self, x, y, yaw, timeout):
        """Send a goal and wait for its end (sim time); (state, text, sim seconds taken)."""
        t0 = rospy.Time.now().to_sec()
        self.client.send_goal(goal_msg(x, y, yaw))
        deadline = t0 + timeout
        while rospy.Time.now().to_sec() < deadline:
            if self.client.wait_for_result(rospy.Duration(0.2)):
                break
        state = self.client.get_state()
        if state in (GoalStatus.PENDING, GoalStatus.ACTIVE):
            s = self.last_status()
            self.client.cancel_goal()
            self.fail("goal (%.2f, %.2f, %.2f) not done in %.0f s of sim time: move_base is %s "
                      "(recovery '%s', reason '%s', %.2f m to go)" %
                      (x, y, yaw, timeout, s.state, s.recovery, s.reason, s.distance_to_goal))
        return state, self.client.get_goal_status_text(), rospy.Time.now().to_sec() - t0

    def truth_error(self, x, y, yaw):
        # The robot is at rest: the truth half a second later is where it stopped (a late
        # callback cannot show it still turning).
        wait_sim_time(rospy.Time.now().to_sec() + 0.5)
        tx, ty, tyaw = pose_of(self.truth.latest())
        return math.hypot(tx - x, ty - y), abs(angle_diff(tyaw, yaw))

    def expect_refused(self, goal, words):
        t0 = rospy.Time.now().to_sec()
        start = pose_of(self.truth.latest())
        self.client.send_goal(goal)
        ok = False
        while rospy.Time.now().to_sec() < t0 + REFUSE_TIME + 5.0 and not ok:
            ok = self.client.wait_for_result(rospy.Duration(0.2))
        self.assertTrue(ok, "no answer to a bad goal (%s)" % words)
        took = rospy.Time.now().to_sec() - t0
        self.assertEqual(self.client.get_state(), GoalStatus.ABORTED)
        text = self.client.get_goal_status_text()
        self.assertIn(words, text)
        self.assertLessEqual(took, REFUSE_TIME, "answered in %.1f s" % took)
        end = pose_of(self.truth.latest())
        self.assertLess(math.hypot(end[0] - start[0], end[1] - start[1]), 0.02,
                        "the robot moved on a refused goal")
        return text

    # -- cases -----------------------------------------------------------------------------
    def test_1_goals_reached_where_asked_without_touching(self):
        report = []
        for goal in self.goals:
            x, y, yaw = goal[:3]
            truth_xy = goal[3] if len(goal) > 3 else TRUTH_XY
            before = self.collisions()
            state, text, took = self.go(x, y, yaw, GOAL_TIME)
            xy, dyaw = self.truth_error(x, y, yaw)
            report.append("(%.1f, %.1f): %s in %.1f s, %.3f m / %.3f rad by truth" %
                          (x, y, STATE_NAMES.get(state, state), took, xy, dyaw))
            rospy.loginfo("test_nav %s: %s", self.robot, report[-1])
            self.assertEqual(state, GoalStatus.SUCCEEDED, "; ".join(report) + ": " + text)
            self.assertEqual(self.collisions(), before, "touched something: " + report[-1])
            self.assertLessEqual(xy, truth_xy, "; ".join(report))
            self.assertLessEqual(dyaw, TRUTH_YAW, "; ".join(report))
        print("test_nav %s: %s" % (self.robot, "; ".join(report)))

    def test_2_bad_goals_are_refused_with_a_reason(self):
        self.expect_refused(goal_msg(float("nan"), 0.0, 0.0), "not finite")
        self.expect_refused(goal_msg(1.0, 0.0, 0.0, q=(0.0, 0.0, 0.0, 2.0)), "unit quaternion")
        self.expect_refused(goal_msg(1.0, 0.0, 0.0, q=(0.0, 0.0, 0.0, 0.0)), "unit quaternion")
        self.expect_refused(goal_msg(1.0, 0.0, 0.0, frame="nowhere"), "'nowhere'")
        self.expect_refused(goal_msg(40.0, 0.0, 0.0), "outside the map")
        self.expect_refused(goal_msg(-4.7, 3.1, 0.0), "in an obstacle")  # the crate's middle
        self.expect_refused(goal_msg(-6.4, 0.0, 0.0), "unknown space")    # beyond the wall
        self.assertEqual(self.last_status().state in ("idle", "aborted", "succeeded"), True)

    def test_3_preempted_by_a_new_goal_then_cancelled(self):
        x0, y0, _ = pose_of(self.truth.latest())
        self.client.send_goal(goal_msg(2.5, -3.0, 0.0))
        wait_sim_time(rospy.Time.now().to_sec() + 3.0)
        first = self.client.gh  # actionlib's handle of the first goal
        self.client.send_goal(goal_msg(-1.0, -0.5, 0.0))
        wait_sim_time(rospy.Time.now().to_sec() + 1.0)
        self.assertEqual(first.get_goal_status(), GoalStatus.PREEMPTED)
        self.assertEqual(self.client.get_state(), GoalStatus.ACTIVE)
        wait_sim_time(rospy.Time.now().to_sec() + 2.0)
        self.client.cancel_goal()
        self.assertTrue(self.client.wait_for_result(rospy.Duration(WALL_TIMEOUT)))
        self.assertEqual(self.client.get_state(), GoalStatus.PREEMPTED)
        # Stopped: the truth's speed falls to zero within a second.
        wait_sim_time(rospy.Time.now().to_sec() + 1.0)
        v = self.truth.latest().twist.twist
        self.assertLess(abs(v.linear.x) + abs(v.angular.z), 0.02, "still moving after cancel")

    def test_4_make_plan_and_clear_costmaps(self):
        start = PoseStamped()  # empty frame: from the robot
        goal = PoseStamped()
        goal.header.frame_id = "map"
        goal.pose.position.x, goal.pose.position.y = 2.0, 3.0
        goal.pose.orientation.w = 1.0
        plan = self.make_plan(start, goal, 0.0).plan
        self.assertGreater(len(plan.poses), 10)
        x, y, _ = pose_of(self.truth.latest())
        p0 = plan.poses[0].pose.position
        self.assertLess(math.hypot(p0.x - x, p0.y - y), 0.2)
        p1 = plan.poses[-1].pose.position  # the goal, or moved by default_tolerance (0.2 m)
        self.assertLessEqual(math.hypot(p1.x - 2.0, p1.y - 3.0), 0.2)
        self.clear()

    def test_5_simple_goal_topic_goes_through_the_action(self):
        n = self.results.count()
        g = PoseStamped()
        g.header.frame_id = "map"
        g.header.stamp = rospy.Time.now()
        g.pose.position.x, g.pose.position.y = 0.0, 0.0
        g.pose.orientation.w = 1.0
        self.simple_goal.publish(g)
        r = self.results.wait_for(lambda m: len(m) > n, "the simple goal's result",
                                  timeout=WALL_TIMEOUT * 2)
        self.assertEqual(r.status.status, GoalStatus.SUCCEEDED, r.status.text)
        self.assertLess(self.truth_error(0.0, 0.0, 0.0)[0], 0.10)

    def test_6_low_bench_is_learned_after_one_touch_at_most(self):
        """The arena's low bench (0.25 m) is under the alternative robot's laser (0.32 m): it
        must touch it at most once, back off and go round; the benchmark robot sees it."""
        state, text, _ = self.go(-1.6, 0.6, math.pi / 2, GOAL_TIME)
        self.assertEqual(state, GoalStatus.SUCCEEDED, text)
        before = self.contacts.count()
        state, text, took = self.go(-0.9, 1.9, math.pi / 2, GOAL_TIME)
        touches = self.touches_since(before)
        rospy.loginfo("test_nav %s: behind the low bench in %.1f s, %d touch(es)", self.robot,
                      took, touches)
        print("test_nav %s: behind the low bench in %.1f s, %d touch(es), bumps %d" %
              (self.robot, took, touches, self.last_status().bumps))
        self.assertEqual(state, GoalStatus.SUCCEEDED, text)
        self.assertLessEqual(touches, 1 if self.robot == "alternative" else 0)


if __name__ == "__main__":
    rostest.rosrun("whereami", "test_nav", NavTest, sys.argv)
