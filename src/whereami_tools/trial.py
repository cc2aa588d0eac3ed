"""One trial of the experiment, as a ROS node (scripts/trial_node.py, started by
launch/trial.launch beside the stack under test): prepare the localiser for the scenario,
send one goal through move_base's action, watch ground truth, the localiser's tf, the
contacts and the navigation node's status, and end the trial with an outcome; then write the
trial's row (JSON) and trajectory (CSV) and exit, which takes the launch down.

It speaks only the interfaces any amcl / move_base stack has (tf map -> base_footprint,
amcl_pose, initialpose, global_localization, the move_base action), plus the world's
ground_truth, contacts and teleport; move_base/nav_status is read when there is one.
Outcomes and metrics: docs/experiment.md."""
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time

import actionlib
import rospy
import tf2_ros
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import Pose2D, PoseWithCovarianceStamped, Twist
from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal
from nav_msgs.msg import Odometry
from std_srvs.srv import Empty

from whereami_tools import metrics, pace
from whereami_tools.results import write_trajectory

SAMPLE_PERIOD = 0.1  # s of sim time between trajectory samples
BESIDE_TOPICS = {"ekf": "ekf_pose", "mcl": "amcl_pose"}


def _goal(x, y, yaw, stamp):
    g = MoveBaseGoal()
    g.target_pose.header.frame_id = "map"
    g.target_pose.header.stamp = stamp
    g.target_pose.pose.position.x, g.target_pose.pose.position.y = x, y
    g.target_pose.pose.orientation.z = math.sin(yaw / 2)
    g.target_pose.pose.orientation.w = math.cos(yaw / 2)
    return g


class Trial:
    def __init__(self):
        p = rospy.get_param
        self.scenario = p("~scenario", "paper")
        self.localiser = p("~localiser", "mcl")
        self.goal = tuple(p("~goal"))
        self.time_limit = float(p("~time_limit", 300.0))   # s of sim time from the goal
        self.stuck_window = float(p("~stuck_time", 30.0))  # s without moving stuck_distance
        self.stuck_distance = float(p("~stuck_distance", 0.25))
        self.truth_xy = float(p("~truth_xy", 0.25))        # m: success must agree with truth
        self.truth_yaw = float(p("~truth_yaw", 0.15))
        self.kidnap_after = float(p("~kidnap_after", 0.0))  # m driven, then teleport
        self.kidnap_to = tuple(p("~kidnap_to", []))
        self.beside = p("~beside", "")
        self.screenshots = p("~screenshots", "")  # a directory: rviz at start, mid, goal
        self.out = p("~out")
        self.traj = p("~trajectory")
        self.lock = threading.Lock()
        self.truth = None
        self.beside_pose = None
        self.nav = None
        self.max_recoveries = None
        self.touches = metrics.TouchCounter()
        self.t0 = None            # sim time the goal was sent
        self.converged_at = None  # since when the localiser says it has converged
        rospy.Subscriber("ground_truth", Odometry, self._on_truth, queue_size=50)
        try:
            from whereami.msg import Contacts, NavStatus
            rospy.Subscriber("contacts", Contacts, self._on_contacts, queue_size=200)
            rospy.Subscriber("move_base/nav_status", NavStatus, self._on_nav, queue_size=50)
            from whereami.msg import LocaliserStatus
            if self.localiser in ("mcl", "ekf"):
                rospy.Subscriber(self.localiser + "/status", LocaliserStatus, self._on_status,
                                 queue_size=50)
        except ImportError:  # pragma: no cover - the package's messages are always built
            pass
        if self.beside:
            rospy.Subscriber(BESIDE_TOPICS[self.beside], PoseWithCovarianceStamped,
                             self._on_beside, queue_size=50)
        self.cmd = rospy.Publisher("cmd_vel", Twist, queue_size=1)
        self.initialpose = rospy.Publisher("initialpose", PoseWithCovarianceStamped,
                                           queue_size=1, latch=True)
        self.tf = tf2_ros.Buffer(rospy.Duration(30.0))
        self.tf_listener = tf2_ros.TransformListener(self.tf)

    # -- callbacks ---------------------------------------------------------------------------
    def _on_truth(self, m):
        with self.lock:
            self.truth = m

    def _on_contacts(self, m):
        with self.lock:
            self.touches.add(m.header.stamp.to_sec(), m.in_contact)

    def _on_nav(self, m):
        with self.lock:
            self.nav = m
            self.max_recoveries = max(self.max_recoveries or 0, m.recoveries)

    def _on_status(self, m):
        with self.lock:
            if m.converged and self.converged_at is None and self.t0 is not None:
                self.converged_at = m.header.stamp.to_sec()
            elif not m.converged:
                self.converged_at = None

    def _on_beside(self, m):
        with self.lock:
            self.beside_pose = metrics.pose_of(m)

    # -- helpers -----------------------------------------------------------------------------
    def wait(self, condition, what, wall_timeout=60.0):
        wall_timeout = pace.wall(wall_timeout)  # a slowed world needs longer
        t0 = time.time()
        while not condition():
            if rospy.is_shutdown():
                raise RuntimeError("shut down while waiting for %s" % what)
            if time.time() - t0 > wall_timeout:
                raise RuntimeError("timed out (%.0f s of wall time) waiting for %s"
                                   % (wall_timeout, what))
            rospy.rostime.wallsleep(0.01)

    def sleep_sim(self, seconds):
        end = rospy.Time.now().to_sec() + seconds
        self.wait(lambda: rospy.Time.now().to_sec() >= end, "sim time to pass %.1f s" % seconds)

    def truth_pose(self):
        with self.lock:
            return metrics.pose_of(self.truth), self.truth.header.stamp

    def estimate_at(self, stamp):
        try:
            t = self.tf.lookup_transform("map", "base_footprint", stamp, rospy.Duration(0.0))
        except tf2_ros.ExtrapolationException:
            try:  # the localiser's last map->odom with the newest odometry
                t = self.tf.lookup_transform("map", "base_footprint", rospy.Time(0))
            except tf2_ros.TransformException:
                return None
            if abs((t.header.stamp - stamp).to_sec()) > 0.5:
                return None
        except tf2_ros.TransformException:
            return None
        q = t.transform.rotation
        return (t.transform.translation.x, t.transform.translation.y, metrics.yaw_of(q))

    def publish_initialpose(self, pose, var_xy, var_yaw):
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = "map"
        msg.header.stamp = rospy.Time.now()
        msg.pose.pose.position.x, msg.pose.pose.position.y = pose[0], pose[1]
        msg.pose.pose.orientation.z = math.sin(pose[2] / 2)
        msg.pose.pose.orientation.w = math.cos(pose[2] / 2)
        cov = [0.0] * 36
        cov[0] = cov[7] = var_xy
        cov[35] = var_yaw
        msg.pose.covariance = cov
        self.initialpose.publish(msg)

    def prepare_localiser(self, truth):
        if self.scenario != "global" and self.localiser == "none":
            # The user's own localiser is told the start as rviz's 2D Pose Estimate would,
            # with amcl's default initial covariance (ours start so from the launch file).
            self.publish_initialpose(truth, 0.5 * 0.5, (math.pi / 12) ** 2)
        if self.scenario == "tracking":
            self.publish_initialpose(truth, 0.02 ** 2, 0.02 ** 2)
            self.wait(lambda: metrics.within(truth, self.estimate_at(rospy.Time(0)), 0.1, 0.1),
                      "the localiser to take the initial pose", 30.0)
        elif self.scenario == "global":
            rospy.wait_for_service("global_localization", timeout=60.0)
            rospy.ServiceProxy("global_localization", Empty)()
            # amcl's way to make the spread show at once (else the pose before it, right,
            # stays on tf until the robot has moved update_min_d, and scores as localised)
            try:
                rospy.wait_for_service("request_nomotion_update", timeout=5.0)
                rospy.ServiceProxy("request_nomotion_update", Empty)()
            except rospy.ROSException:
                rospy.logwarn("trial: no request_nomotion_update service; the localiser's "
                              "first pose after global_localization may lag")
            try:
                self.wait(lambda: not metrics.within(truth, self.estimate_at(rospy.Time(0)),
                                                     0.05, 0.05),
                          "the estimate to change after global_localization", 10.0)
            except RuntimeError as e:  # it may have found the start at once
                rospy.logwarn("trial: %s", e)

    # -- rviz screenshots (screenshot.py --series), for the report -------------------------
    def start_screenshots(self):
        """rviz on a private X server, its first picture (the start) taken before the goal
        is sent, with the robot at rest; None when it cannot be had (the trial goes on)."""
        os.makedirs(self.screenshots, exist_ok=True)
        script = os.path.join(os.path.dirname(os.path.abspath(sys.argv[0])), "screenshot.py")
        log = open(os.path.join(self.screenshots, "screenshot.log"), "w")
        proc = subprocess.Popen(["/usr/bin/python3", script, "--series", self.screenshots,
                                 "--out", os.path.join(self.screenshots, "start.png"),
                                 "--timeout", "1200"], stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        start = os.path.join(self.screenshots, "start.png")
        try:
            self.wait(lambda: os.path.exists(start) or proc.poll() is not None,
                      "rviz's first picture", 180.0)
        except RuntimeError as e:
            rospy.logwarn("trial: no screenshots: %s", e)
        if not os.path.exists(start):
            rospy.logwarn("trial: no screenshots (screenshot.py: see %s)", log.name)
            self.stop_screenshots(proc)
            return None
        return proc

    def request_screenshot(self, proc, name, wait=False):
        if proc is None:
            return
        with open(os.path.join(self.screenshots, name + ".request"), "w"):
            pass
        if wait:
            png = os.path.join(self.screenshots, name + ".png")
            try:
                self.wait(lambda: os.path.exists(png) or proc.poll() is not None,
                          "the %s screenshot" % name, 60.0)
            except RuntimeError as e:
                rospy.logwarn("trial: %s", e)

    def stop_screenshots(self, proc):
        if proc is None:
            return
        with open(os.path.join(self.screenshots, "done"), "w"):
            pass
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()

    # -- the trial ---------------------------------------------------------------------------
    def run(self):
        wall0 = time.time()
        self.wait(lambda: self.truth is not None, "ground_truth")
        client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        if not client.wait_for_server(rospy.Duration(60.0)):
            raise RuntimeError("no move_base action server after 60 s")
        self.wait(lambda: self.estimate_at(rospy.Time(0)) is not None,
                  "the localiser's map -> base_footprint on tf")
        # As the paper's robots: the stack up and its sensors heard (a second of sim time
        # after the localiser's first pose), then the goal.
        self.sleep_sim(1.0)
        truth, _ = self.truth_pose()
        self.prepare_localiser(truth)
        shots = self.start_screenshots() if self.screenshots else None
        mid_at = math.hypot(self.goal[0] - truth[0], self.goal[1] - truth[1]) / 2
        t0 = self.t0 = rospy.Time.now().to_sec()
        client.send_goal(_goal(self.goal[0], self.goal[1], self.goal[2], rospy.Time.now()))
        samples, beside_samples = [], []
        stuck = metrics.ProgressWatch(self.stuck_window, self.stuck_distance)
        kidnapped = False
        outcome = reason = None
        goal_time = None
        next_sample = t0
        while outcome is None:
            if rospy.is_shutdown():
                raise RuntimeError("shut down during the trial")
            now = rospy.Time.now().to_sec()
            if now >= next_sample:
                next_sample = now + SAMPLE_PERIOD
                truth, stamp = self.truth_pose()
                t = stamp.to_sec()
                samples.append((t, truth, self.estimate_at(stamp)))
                with self.lock:
                    beside_samples.append((t, truth, self.beside_pose))
                if shots is not None and mid_at is not None and \
                        metrics.path_length([s[1] for s in samples]) >= mid_at:
                    self.request_screenshot(shots, "mid")
                    mid_at = None
                if stuck.add(t, truth):
                    outcome = "stuck"
                    reason = ("no progress: moved less than %.2f m in %.0f s at (%.2f, %.2f)"
                              % (self.stuck_distance, self.stuck_window, truth[0], truth[1]))
                    with self.lock:
                        nav = self.nav
                    if nav is not None:
                        reason += "; move_base was %s%s, %d recoveries" % (
                            nav.state, " (%s)" % nav.recovery if nav.recovery else "",
                            nav.recoveries)
                    break
                if (self.kidnap_to and not kidnapped and self.kidnap_after > 0 and
                        metrics.path_length([s[1] for s in samples]) >= self.kidnap_after):
                    kidnapped = True
                    from whereami.srv import Teleport
                    rospy.wait_for_service("world/teleport", timeout=10.0)
                    rospy.ServiceProxy("world/teleport", Teleport)(Pose2D(*self.kidnap_to))
            state = client.get_state()
            if state == GoalStatus.SUCCEEDED:
                self.sleep_sim(0.5)  # at rest: where it stopped
                truth, stamp = self.truth_pose()
                samples.append((stamp.to_sec(), truth, self.estimate_at(stamp)))
                goal = self.goal
                err_xy = math.hypot(truth[0] - goal[0], truth[1] - goal[1])
                err_yaw = abs(metrics.angle_diff(truth[2], goal[2]))
                if err_xy <= self.truth_xy and err_yaw <= self.truth_yaw:
                    outcome, goal_time = "reached", now - t0
                else:
                    outcome = "aborted"
                    reason = ("move_base reported success %.2f m / %.2f rad from the goal by "
                              "ground truth (mislocalised)" % (err_xy, err_yaw))
            elif state in (GoalStatus.ABORTED, GoalStatus.REJECTED, GoalStatus.PREEMPTED,
                           GoalStatus.RECALLED, GoalStatus.LOST):
                outcome = "aborted"
                reason = (client.get_goal_status_text()
                          or "the goal ended in state %d with no text" % state)
            elif now - t0 > self.time_limit:
                outcome = "timeout"
                with self.lock:
                    nav = self.nav
                reason = ("not there after %.0f s of sim time" % self.time_limit +
                          (": move_base %s (%s)" % (nav.state, nav.reason or nav.recovery)
                           if nav is not None else ""))
            else:
                rospy.rostime.wallsleep(0.005)
        if outcome != "reached":
            client.cancel_all_goals()
        self.cmd.publish(Twist())
        self.request_screenshot(shots, "goal" if outcome == "reached" else "end", wait=True)
        self.stop_screenshots(shots)
        with self.lock:
            touches = self.touches.count
            recoveries = self.max_recoveries
            converged_at = self.converged_at
        if outcome != "reached" and touches > 0 and outcome in ("stuck", "timeout", "aborted"):
            reason = "touched something %d time(s); %s" % (touches, reason)
            outcome = "collision" if outcome != "aborted" else outcome
        rmse, max_err = metrics.error_stats(samples)
        final_xy, final_yaw = metrics.final_errors(samples)
        b_rmse, b_max = metrics.error_stats(beside_samples)
        b_final, _ = metrics.final_errors(beside_samples)
        end_truth = samples[-1][1] if samples else None
        row = {
            "goal_pos_err_m": (math.hypot(end_truth[0] - self.goal[0],
                                          end_truth[1] - self.goal[1]) if end_truth else None),
            "goal_yaw_err_rad": (abs(metrics.angle_diff(end_truth[2], self.goal[2]))
                                 if end_truth else None),
            "outcome": outcome, "reason": reason or "",
            "localise_time_s": metrics.localise_time(samples, t0=t0),
            "goal_time_s": goal_time,
            "final_pos_err_m": final_xy, "final_yaw_err_rad": final_yaw,
            "rmse_pos_m": rmse, "max_pos_err_m": max_err,
            "path_length_m": metrics.path_length([s[1] for s in samples]),
            "collisions": touches, "recoveries": recoveries,
            "wall_time_s": time.time() - wall0,
            "beside_final_pos_err_m": b_final, "beside_rmse_pos_m": b_rmse,
            "beside_max_pos_err_m": b_max,
            "converged_time_s": (max(0.0, converged_at - t0) if converged_at is not None
                                 else None),
        }
        beside_at = {s[0]: s[2] for s in beside_samples}
        write_trajectory(self.traj, [(t,) + tuple(truth) + _or_none(est) + _or_none(beside_at.get(t))
                                     for t, truth, est in samples])
        return row


def _or_none(pose):
    return (None, None, None) if pose is None else tuple(pose)


def _write_json(path, row):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(row, f)
    os.replace(tmp, path)


def main():
    rospy.init_node("trial")
    out = rospy.get_param("~out")
    try:
        row = Trial().run()
    except Exception as e:  # a trial that cannot run is recorded, never dropped
        rospy.logerr("trial: %s", e)
        row = {"outcome": "crashed", "reason": "trial: %s" % e}
    _write_json(out, row)
    rospy.loginfo("trial: %s%s", row["outcome"], (" (%s)" % row["reason"]) if row.get("reason")
                  else "")
    rospy.signal_shutdown("trial done")
