"""The soak's watch node (scripts/soak_node.py, started by launch/soak.launch beside the
stack): sends random reachable goals to move_base one after another for ~hours of wall time,
and every ~sample_period wall seconds writes a row of samples.csv: simulated time, goals so
far, the MCL's and the EKF's squared position errors against ground truth since the last row
(each estimate scored against the truth at its own stamp), their update times, and for every
watched node its pid, resident set (VmRSS) and CPU seconds (utime + stime) from /proc. Each
goal is a row of goals.csv; anything odd goes to events.log. When the hours are up it shuts
down, which (a required node) takes the launch down. The judging is whereami_tools.soak's."""
import bisect
import collections
import csv
import math
import os
import random
import threading
import time
import xmlrpc.client

import actionlib
import rosgraph
import rospy
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import PoseWithCovarianceStamped
from move_base_msgs.msg import MoveBaseAction
from nav_msgs.msg import Odometry

from whereami.msg import LocaliserStatus
from whereami_tools import metrics
from whereami_tools.maps import GridMap
from whereami_tools.soak import WATCHED
from whereami_tools.trial import _goal

CLEARANCE = 0.45        # m a goal's route keeps from obstacles (as the experiment's random)
POSE_CLEARANCE = 0.5    # m a goal keeps, so the robot can turn on it
MIN_DISTANCE = 3.0      # m between one goal and the next
GOAL_LIMIT = 300.0      # s of sim time a goal may take before it is cancelled
TICKS = os.sysconf("SC_CLK_TCK")


def proc_stats(pid):
    """(rss MB, cpu s) of a process, or (None, None) when it is gone."""
    try:
        with open("/proc/%d/status" % pid) as f:
            rss = next(int(line.split()[1]) for line in f if line.startswith("VmRSS:")) / 1024.0
        with open("/proc/%d/stat" % pid) as f:
            fields = f.read().rsplit(")", 1)[1].split()
        cpu = (int(fields[11]) + int(fields[12])) / float(TICKS)  # utime, stime
        return rss, cpu
    except (OSError, StopIteration, ValueError, IndexError):
        return None, None


class ErrorTrack:
    """Squared position errors of a localiser's poses against the truth at their stamps."""

    def __init__(self):
        self.sq, self.n, self.max, self.update_s, self.updates, self.update_n = 0.0, 0, 0.0, 0.0, 0, 0

    def take(self):
        out = (self.sq, self.n, self.max, self.update_s / self.update_n if self.update_n else 0.0)
        self.sq, self.n, self.max, self.update_s, self.update_n = 0.0, 0, 0.0, 0.0, 0
        return out


class SoakWatch:
    def __init__(self):
        self.hours = float(rospy.get_param("~hours"))
        self.out = rospy.get_param("~out")
        self.period = float(rospy.get_param("~sample_period", 60.0))
        self.rng = random.Random(int(rospy.get_param("~seed", 1)))
        self.grid = GridMap.load(rospy.get_param("~world"))
        self.lock = threading.Lock()
        self.truth = collections.deque(maxlen=2000)  # (t, pose), 50 Hz: 40 s
        self.truth_t = collections.deque(maxlen=2000)
        self.track = {"mcl": ErrorTrack(), "ekf": ErrorTrack()}
        self.goals_sent = self.goals_ended = self.goals_reached = 0
        self.driving = False
        self.pids = {}
        self.master = rosgraph.Master(rospy.get_name())
        self.events = open(os.path.join(self.out, "events.log"), "a")
        rospy.Subscriber("ground_truth", Odometry, self._on_truth, queue_size=100)
        rospy.Subscriber("amcl_pose", PoseWithCovarianceStamped,
                         lambda m: self._on_pose("mcl", m), queue_size=20)
        rospy.Subscriber("ekf_pose", PoseWithCovarianceStamped,
                         lambda m: self._on_pose("ekf", m), queue_size=20)
        rospy.Subscriber("mcl/status", LocaliserStatus, lambda m: self._on_status("mcl", m),
                         queue_size=20)
        rospy.Subscriber("ekf/status", LocaliserStatus, lambda m: self._on_status("ekf", m),
                         queue_size=20)

    def event(self, text):
        line = "wall %.0f s, sim %.1f s: %s" % (time.time() - self.wall0,
                                               rospy.Time.now().to_sec(), text)
        rospy.logwarn("soak: %s", line)
        with self.lock:
            self.events.write(line + "\n")
            self.events.flush()

    # -- subscriptions ----------------------------------------------------------------------
    def _on_truth(self, m):
        with self.lock:
            self.truth.append(metrics.pose_of(m))
            self.truth_t.append(m.header.stamp.to_sec())

    def _truth_at(self, t):
        i = bisect.bisect_left(self.truth_t, t)
        best = None
        for j in (i - 1, i):
            if 0 <= j < len(self.truth_t) and abs(self.truth_t[j] - t) <= 0.05:
                if best is None or abs(self.truth_t[j] - t) < abs(self.truth_t[best] - t):
                    best = j
        return None if best is None else self.truth[best]

    def _on_pose(self, which, m):
        est = metrics.pose_of(m)
        with self.lock:
            truth = self._truth_at(m.header.stamp.to_sec())
            if truth is None:
                return
            e = math.hypot(est[0] - truth[0], est[1] - truth[1])
            tr = self.track[which]
            tr.sq += e * e
            tr.n += 1
            tr.max = max(tr.max, e)

    def _on_status(self, which, m):
        with self.lock:
            tr = self.track[which]
            tr.updates = m.updates
            tr.update_s += m.update_time
            tr.update_n += 1

    # -- the nodes' processes ----------------------------------------------------------------
    def pid_of(self, name):
        try:
            uri = self.master.lookupNode("/" + name)
            code, _, pid = xmlrpc.client.ServerProxy(uri).getPid("/soak")
            return int(pid) if code == 1 else None
        except Exception:  # a node that is gone does not answer, however it fails
            return None

    def sample(self, writer):
        row = {"wall_s": "%.1f" % (time.time() - self.wall0),
               "sim_s": "%.2f" % rospy.Time.now().to_sec()}
        with self.lock:
            row.update(goals_sent=self.goals_sent, goals_ended=self.goals_ended,
                       goals_reached=self.goals_reached, driving=int(self.driving),
                       mcl_updates=self.track["mcl"].updates)
            for which in ("mcl", "ekf"):
                sq, n, mx, upd = self.track[which].take()
                row.update({which + "_sq_sum": "%.6f" % sq, which + "_count": n,
                            which + "_max_m": "%.4f" % mx, which + "_update_ms": "%.3f" % (1e3 * upd)})
        for name in WATCHED:
            pid = self.pid_of(name)
            rss, cpu = proc_stats(pid) if pid else (None, None)
            if pid and name in self.pids and self.pids[name] != pid:
                self.event("%s restarted (pid %d, was %d)" % (name, pid, self.pids[name]))
            if not pid and self.pids.get(name):
                self.event("%s is gone (was pid %d)" % (name, self.pids[name]))
            if pid:
                self.pids[name] = pid
            row[name + "_pid"] = pid or 0
            row[name + "_rss_mb"] = "%.3f" % rss if rss is not None else "nan"
            row[name + "_cpu_s"] = "%.2f" % cpu if cpu is not None else "nan"
        writer.writerow(row)

    def sampler(self):
        fields = ["wall_s", "sim_s", "goals_sent", "goals_ended", "goals_reached", "driving",
                  "mcl_updates"]
        for which in ("mcl", "ekf"):
            fields += [which + "_sq_sum", which + "_count", which + "_max_m", which + "_update_ms"]
        for name in WATCHED:
            fields += [name + "_pid", name + "_rss_mb", name + "_cpu_s"]
        with open(os.path.join(self.out, "samples.csv"), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields)
            w.writeheader()
            next_t = self.wall0
            while not rospy.is_shutdown() and not self.done.is_set():
                self.sample(w)
                f.flush()
                next_t += self.period
                self.done.wait(max(0.0, next_t - time.time()))
            self.sample(w)  # the last one, at the end

    # -- the goals ---------------------------------------------------------------------------
    def current_truth(self):
        with self.lock:
            return self.truth[-1] if self.truth else None

    def run(self):
        self.wall0 = time.time()
        self.done = threading.Event()
        end = self.wall0 + self.hours * 3600.0
        client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        sampler = threading.Thread(target=self.sampler, daemon=True)
        sampler.start()
        if not client.wait_for_server(rospy.Duration(120.0)):
            self.event("no move_base action server within 120 s")
        with open(os.path.join(self.out, "goals.csv"), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["goal", "sent_sim_s", "ended_sim_s", "outcome", "reason", "goal_x",
                        "goal_y", "goal_yaw", "end_x", "end_y", "end_yaw", "off_m"])
            while not rospy.is_shutdown() and time.time() < end:
                here = self.current_truth()
                if here is None:
                    rospy.rostime.wallsleep(0.1)
                    continue
                try:
                    _, goal = self.grid.random_pair(self.rng, CLEARANCE, MIN_DISTANCE,
                                                    anchor=here, pose_clearance=POSE_CLEARANCE)
                except Exception as e:  # the robot somewhere no goal is reachable from
                    self.event("no goal reachable from (%.2f, %.2f): %s" % (here[0], here[1], e))
                    rospy.rostime.wallsleep(5.0)
                    continue
                sent = rospy.Time.now()
                with self.lock:
                    self.goals_sent += 1
                    self.driving = True
                client.send_goal(_goal(goal[0], goal[1], goal[2], sent))
                limit = rospy.Duration(GOAL_LIMIT)
                answered = False
                while not rospy.is_shutdown() and time.time() < end:
                    if client.wait_for_result(rospy.Duration(1.0)):
                        answered = True
                        break
                    if rospy.Time.now() - sent > limit:
                        break
                state = client.get_state()
                if answered and state == GoalStatus.SUCCEEDED:
                    outcome, reason = "reached", ""
                elif answered:
                    outcome, reason = "aborted", client.get_goal_status_text()
                    self.event("goal %d aborted: %s" % (self.goals_sent, reason))
                elif time.time() >= end or rospy.is_shutdown():
                    outcome, reason = "cut", "the soak ended"
                    client.cancel_goal()
                else:
                    outcome, reason = "no answer", "no result in %.0f s of sim time" % GOAL_LIMIT
                    self.event("goal %d: %s" % (self.goals_sent, reason))
                    client.cancel_goal()
                stop = self.current_truth()
                with self.lock:
                    self.driving = False
                    if outcome != "cut":
                        self.goals_ended += 1
                    self.goals_reached += outcome == "reached"
                w.writerow([self.goals_sent, "%.2f" % sent.to_sec(),
                            "%.2f" % rospy.Time.now().to_sec(), outcome, reason,
                            "%.3f" % goal[0], "%.3f" % goal[1], "%.3f" % goal[2],
                            "%.3f" % stop[0], "%.3f" % stop[1], "%.3f" % stop[2],
                            "%.3f" % math.hypot(stop[0] - goal[0], stop[1] - goal[1])])
                f.flush()
        self.done.set()
        sampler.join(timeout=60.0)
        self.events.close()
        rospy.signal_shutdown("the soak's hours are up")


def main():
    rospy.init_node("soak")
    try:
        SoakWatch().run()
    except Exception as e:  # recorded, then the launch goes down: the judge sees it
        rospy.logerr("soak: %s", e)
        with open(os.path.join(rospy.get_param("~out"), "events.log"), "a") as f:
            f.write("the watch failed: %s\n" % e)
        rospy.signal_shutdown("the watch failed")
