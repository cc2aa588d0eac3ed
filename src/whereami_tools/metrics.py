"""Planar poses and the experiment's metrics, defined once (docs/experiment.md) and used by the
experiment runner, replay, the demo and the rostests. No ROS: poses are (x, y, yaw) tuples,
a trajectory is a list of samples (t, truth, estimate) with estimate None where there was none.

- localise_time: the first time at which the estimate is within `xy` m and `yaw` rad of the
  truth and stays so for `hold` s (every sample of [t, t + hold], and the samples reach t + hold).
- position errors: Euclidean distance of the estimate from the truth, at the truth's stamps;
  RMSE and max over every sample that has an estimate.
- path length: the truth's polyline, steps below `min_step` m (a robot at rest, jitter) merged.
"""
import math


def yaw_of(q):
    """Yaw of a quaternion with fields x, y, z, w."""
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def pose_of(msg):
    """(x, y, yaw) of an Odometry or PoseWithCovarianceStamped message."""
    p = msg.pose.pose
    return (p.position.x, p.position.y, yaw_of(p.orientation))


def angle_diff(a, b):
    """a - b wrapped to [-pi, pi]."""
    return math.atan2(math.sin(a - b), math.cos(a - b))


def relative(a, b):
    """b expressed in a's frame (a^-1 * b) for planar poses."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    c, s = math.cos(a[2]), math.sin(a[2])
    return (c * dx + s * dy, -s * dx + c * dy, angle_diff(b[2], a[2]))


def pos_error(truth, est):
    return math.hypot(est[0] - truth[0], est[1] - truth[1])


def yaw_error(truth, est):
    return abs(angle_diff(est[2], truth[2]))


def within(truth, est, xy, yaw):
    return est is not None and pos_error(truth, est) <= xy and yaw_error(truth, est) <= yaw


def localise_time(samples, xy=0.25, yaw=0.15, hold=2.0, t0=None):
    """Seconds from t0 (default: the first sample) to the first sample from which the estimate
    stays within (xy, yaw) of the truth for `hold` s; None when it never does."""
    if not samples:
        return None
    t0 = samples[0][0] if t0 is None else t0
    start = None
    for t, truth, est in samples:
        if within(truth, est, xy, yaw):
            if start is None:
                start = t
            if t - start >= hold:
                return max(0.0, start - t0)
        else:
            start = None
    return None


def error_stats(samples):
    """(rmse, max) of the position error over the samples with an estimate; (None, None) when
    none has one."""
    errors = [pos_error(truth, est) for _, truth, est in samples if est is not None]
    if not errors:
        return None, None
    return math.sqrt(sum(e * e for e in errors) / len(errors)), max(errors)


def final_errors(samples):
    """(position, |yaw|) error of the last sample that has an estimate, or (None, None)."""
    for _, truth, est in reversed(samples):
        if est is not None:
            return pos_error(truth, est), yaw_error(truth, est)
    return None, None


def path_length(poses, min_step=0.005):
    """Length of the polyline through `poses` ((x, y, ...) tuples)."""
    length, last = 0.0, None
    for p in poses:
        if last is None:
            last = p
            continue
        step = math.hypot(p[0] - last[0], p[1] - last[1])
        if step >= min_step:
            length += step
            last = p
    return length


class TouchCounter:
    """Counts touch episodes in a stream of (t, in_contact): a touch that starts within
    `debounce` s of the end of the previous one is the same touch (contacts flicker while a
    robot is pressed against something)."""

    def __init__(self, debounce=1.0):
        self.debounce = debounce
        self.count = 0
        self.in_contact = False
        self.last_contact = None
        self.first_touch_t = None

    def add(self, t, in_contact):
        if in_contact:
            if not self.in_contact and (self.last_contact is None
                                        or t - self.last_contact > self.debounce):
                self.count += 1
                if self.first_touch_t is None:
                    self.first_touch_t = t
            self.last_contact = t
        self.in_contact = in_contact


class ProgressWatch:
    """'Stuck': the truth has not moved `distance` m in the last `window` s."""

    def __init__(self, window=30.0, distance=0.25):
        self.window, self.distance = window, distance
        self.anchor = None  # (t, x, y) where the robot last was `distance` away from

    def add(self, t, pose):
        """Feed a truth pose; returns True when the robot is stuck."""
        if self.anchor is None or math.hypot(pose[0] - self.anchor[1],
                                             pose[1] - self.anchor[2]) >= self.distance:
            self.anchor = (t, pose[0], pose[1])
            return False
        return t - self.anchor[0] >= self.window

    def since(self):
        return None if self.anchor is None else self.anchor[0]
