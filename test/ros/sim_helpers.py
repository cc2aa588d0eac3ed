"""Helpers shared by the rostests that drive the world node: recording topics, waiting on
conditions in sim time (never on sleeps), planar poses, and a waypoint driver that steers by
ground truth (the tests may look at the truth; the localiser under test never does)."""
import math
import threading
import time

import rospy
from geometry_msgs.msg import Twist

WALL_TIMEOUT = 60.0  # s of wall time for any one condition


def yaw_of(q):
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def pose_of(msg):
    """(x, y, yaw) of an Odometry or PoseWithCovarianceStamped message."""
    p = msg.pose.pose
    return (p.position.x, p.position.y, yaw_of(p.orientation))


def angle_diff(a, b):
    return math.atan2(math.sin(a - b), math.cos(a - b))


def relative(a, b):
    """b expressed in a's frame (a^-1 * b) for planar poses (x, y, yaw)."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    c, s = math.cos(a[2]), math.sin(a[2])
    return (c * dx + s * dy, -s * dx + c * dy, angle_diff(b[2], a[2]))


class Recorder:
    """Keeps every message of a topic, and lets a test wait for a condition on them."""

    def __init__(self, topic, cls):
        self.msgs = []
        self.cond = threading.Condition()
        self.sub = rospy.Subscriber(topic, cls, self._cb, queue_size=10000)

    def _cb(self, msg):
        with self.cond:
            self.msgs.append(msg)
            self.cond.notify_all()

    def wait_for(self, predicate, what, timeout=WALL_TIMEOUT):
        with self.cond:
            ok = self.cond.wait_for(lambda: predicate(self.msgs), timeout)
        assert ok, "timed out waiting for %s on %s" % (what, self.sub.name)
        return self.msgs[-1]

    def latest(self):
        return self.wait_for(lambda m: len(m) > 0, "a message")

    def count(self):
        with self.cond:
            return len(self.msgs)


def wait_sim_time(t, timeout=WALL_TIMEOUT):
    """Block until sim time reaches t (polling the clock), failing after `timeout` wall s."""
    t0 = time.time()
    while rospy.Time.now().to_sec() < t:
        assert time.time() - t0 < timeout, "sim time did not reach %.1f s" % t
        rospy.rostime.wallsleep(0.002)


class WaypointDriver:
    """Drives a loop of waypoints by ground truth at `speed`, calling `each(t)` every 0.05 s
    of sim time. Turns on the spot when a waypoint is more than 0.5 rad off the heading."""

    def __init__(self, truth, cmd_pub, waypoints, speed=0.3):
        self.truth, self.cmd, self.waypoints, self.speed = truth, cmd_pub, waypoints, speed
        self.next = 0

    def nearest_start(self):
        x, y, _ = pose_of(self.truth.latest())
        self.next = min(range(len(self.waypoints)),
                        key=lambda i: math.hypot(self.waypoints[i][0] - x, self.waypoints[i][1] - y))

    def drive(self, seconds, each=None):
        end = rospy.Time.now().to_sec() + seconds
        while True:
            now = rospy.Time.now().to_sec()
            if now >= end:
                break
            x, y, yaw = pose_of(self.truth.latest())
            gx, gy = self.waypoints[self.next]
            if math.hypot(gx - x, gy - y) < 0.2:
                self.next = (self.next + 1) % len(self.waypoints)
                gx, gy = self.waypoints[self.next]
            err = angle_diff(math.atan2(gy - y, gx - x), yaw)
            t = Twist()
            t.angular.z = max(-1.0, min(1.0, 2.0 * err))
            t.linear.x = self.speed if abs(err) < 0.5 else 0.0
            self.cmd.publish(t)
            if each:
                each(now)
            wait_sim_time(now + 0.05)
        self.cmd.publish(Twist())
