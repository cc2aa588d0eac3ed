"""`scripts/whereami replay`: a recorded bag played into our localiser(s) on a private ROS
master, as fast as they keep up, and their estimates scored against a reference; writes
replay.csv, replay.md and trajectory.png (docs/replay.md).

The pure parts need no ROS and are unit-tested: the TUM reader, the frames and topics found in
a bag's description, the planar tf timeline, the association of estimates with the reference
and the metrics row, whose definitions are metrics.py's (the experiment's).
- Association (as the TUM benchmark's associate.py and evo pair stamps, plus interpolation):
  the reference at t is interpolated linearly between its samples either side of t when both
  are within max_dt of t (yaw along the shorter arc), else its nearest sample within max_dt.
- Estimates are scored at every played scan's stamp. At a scan the localiser updated on, its
  estimate is its published pose; between updates it is the last pose carried by the
  odometry (map <- odom held since that update, odom <- base from the bag's tf): what tf's
  map -> base gives a navigation stack at that time.
"""
import argparse
import bisect
import csv
import importlib
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import types

import yaml

from whereami_tools import metrics
from whereami_tools.experiment import (UsageError, free_port, package_dir, release_port,
                                       terminal_bar)
from whereami_tools.results import _write_atomically, format_cell as _results_cell

LOCALISERS = ("mcl", "ekf")
POSE_TOPICS = {"mcl": "amcl_pose", "ekf": "ekf_pose"}
TF_FLAGS = {"mcl": "tf_broadcast", "ekf": "publish_tf"}
REFERENCE_TYPES = ("nav_msgs/Odometry", "geometry_msgs/PoseStamped",
                   "geometry_msgs/PoseWithCovarianceStamped")
SCAN_TYPE = "sensor_msgs/LaserScan"
DEFAULT_REFERENCE = "/ground_truth"
WITHIN_M = 0.25                       # within_25cm
FIX_XY, FIX_YAW, FIX_HOLD = 0.25, 0.15, 2.0  # first_fix_s (metrics.localise_time)
INITIAL_STDDEV_XY, INITIAL_STDDEV_YAW = 0.1, 0.1  # tracking start around the reference
TF_LEAD_S = 2.0                       # s of tf played before the first scored scan
TF_BATCH = 200                        # transforms published at most in one /tf message
ANSWER_GRACE_S = 0.25                 # s for the last outputs to arrive after the last answer
MOVING_EPS = 1e-6                     # a /tf edge whose value changes more than this moves
STAMP_EPS = 1e-6
COLUMNS = ("localiser", "estimates", "rmse_pos_m", "mean_pos_m", "max_pos_err_m",
           "rmse_yaw_rad", "within_25cm", "first_fix_s", "cpu_s",  # the contract's, then ours
           "rmse_after_fix_m", "final_pos_err_m", "final_yaw_err_rad", "updates",
           "skipped_scans", "scans", "unanswered_scans", "start", "wall_s")
INT_COLUMNS = frozenset(("estimates", "updates", "skipped_scans", "scans", "unanswered_scans"))
TEXT_COLUMNS = frozenset(("localiser", "start"))


# ------------------------------------------------------------------ planar poses

def compose(a, b):
    """a * b for planar poses (x, y, yaw): b given in a's frame, expressed in a's parent."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1],
            metrics.angle_diff(a[2] + b[2], 0.0))


def interpolate(a, b, f):
    """The pose a fraction f of the way from a to b (yaw along the shorter arc)."""
    return (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]),
            metrics.angle_diff(a[2] + f * metrics.angle_diff(b[2], a[2]), 0.0))


def _yaw_of_quaternion(x, y, z, w):
    n = math.sqrt(x * x + y * y + z * z + w * w)
    return metrics.yaw_of(types.SimpleNamespace(x=x / n, y=y / n, z=z / n, w=w / n))


# ------------------------------------------------------------------ reference

class Trajectory:
    """Time-sorted planar poses [(t, (x, y, yaw))] with the association rule of the module
    docstring."""

    def __init__(self, samples, source=""):
        samples = sorted(samples, key=lambda s: s[0])
        self.times = [s[0] for s in samples]
        self.poses = [s[1] for s in samples]
        self.source = source

    def __len__(self):
        return len(self.times)

    def span(self):
        return (self.times[0], self.times[-1]) if self.times else (None, None)

    def at(self, t, max_dt):
        """The pose at t, or None when no sample is within max_dt of t."""
        i = bisect.bisect_left(self.times, t)
        if i < len(self.times) and abs(self.times[i] - t) <= STAMP_EPS:
            return self.poses[i]
        near = [j for j in (i - 1, i) if 0 <= j < len(self.times) and
                abs(self.times[j] - t) <= max_dt]
        if len(near) == 2:
            t0, t1 = self.times[i - 1], self.times[i]
            return interpolate(self.poses[i - 1], self.poses[i], (t - t0) / (t1 - t0))
        return self.poses[near[0]] if near else None


def read_tum(path):
    """A TUM trajectory file (`t x y z qx qy qz qw` a line, `#` comments, blank lines; commas
    taken as spaces) as a Trajectory of planar poses (yaw from the quaternion); UsageError
    naming the file and line on anything else."""
    try:
        with open(path) as f:
            lines = f.read().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise UsageError("--reference %s: cannot be read: %s" % (path, getattr(e, "strerror",
                                                                               None) or e))
    samples = []
    for n, line in enumerate(lines, 1):
        text = line.split("#", 1)[0].replace(",", " ").strip()
        if not text:
            continue
        fields = text.split()
        where = "--reference %s:%d" % (path, n)
        if len(fields) != 8:
            raise UsageError("%s: expected 8 numbers 't x y z qx qy qz qw', got %d field(s): "
                             "'%s'" % (where, len(fields), line.strip()[:60]))
        try:
            t, x, y, _, qx, qy, qz, qw = (float(v) for v in fields)
        except ValueError:
            raise UsageError("%s: not a number in '%s'" % (where, line.strip()[:60]))
        if not all(math.isfinite(v) for v in (t, x, y, qx, qy, qz, qw)):
            raise UsageError("%s: a value is not finite: '%s'" % (where, line.strip()[:60]))
        if qx * qx + qy * qy + qz * qz + qw * qw < 1e-12:
            raise UsageError("%s: the quaternion is zero" % where)
        samples.append((t, (x, y, _yaw_of_quaternion(qx, qy, qz, qw))))
    if not samples:
        raise UsageError("--reference %s: no pose in the file (TUM: t x y z qx qy qz qw)" % path)
    return Trajectory(samples, source=path)


def check_overlap(reference, scan_times, what):
    """UsageError when the reference does not cover any scan's stamp."""
    r0, r1 = reference.span()
    s0, s1 = min(scan_times), max(scan_times)
    if r1 < s0 or r0 > s1:
        raise UsageError("%s spans t = %.3f .. %.3f s but the bag's scans t = %.3f .. %.3f s: "
                         "no overlap (are its stamps on the bag's clock?)" % (what, r0, r1, s0,
                                                                             s1))


# ------------------------------------------------------------------ tf timeline

class TfTimeline:
    """Planar transforms parent <- child over time: static edges one pose, the others
    interpolated linearly between their stamps and held beyond their ends."""

    def __init__(self):
        self.edges = {}   # child -> (parent, times, poses)

    def add(self, parent, child, t, pose, static=False):
        """One transform; a second parent of `child` is ignored (tf keeps a tree)."""
        entry = self.edges.setdefault(child, (parent, [], []))
        if entry[0] != parent:
            return
        if static:
            entry[1][:], entry[2][:] = [t], [pose]
            return
        i = bisect.bisect_right(entry[1], t)
        entry[1].insert(i, t)
        entry[2].insert(i, pose)

    def _edge_at(self, child, t):
        _, times, poses = self.edges[child]
        if len(times) == 1 or t <= times[0]:
            return poses[0]
        if t >= times[-1]:
            return poses[-1]
        i = bisect.bisect_right(times, t)
        t0, t1 = times[i - 1], times[i]
        if t1 - t0 <= STAMP_EPS:
            return poses[i]
        return interpolate(poses[i - 1], poses[i], (t - t0) / (t1 - t0))

    def _chain(self, frame):
        chain = [frame]
        while chain[-1] in self.edges and len(chain) <= len(self.edges):
            chain.append(self.edges[chain[-1]][0])
        return chain

    def _in_ancestor(self, chain, ancestor, t):
        pose = (0.0, 0.0, 0.0)
        for child in reversed(chain[:chain.index(ancestor)]):
            pose = compose(pose, self._edge_at(child, t))
        return pose

    def lookup(self, target, source, t):
        """The pose of `source` in `target` at t; None when they are not connected."""
        up_source, up_target = self._chain(source), self._chain(target)
        common = next((f for f in up_source if f in up_target), None)
        if common is None:
            return None
        return metrics.relative(self._in_ancestor(up_target, common, t),
                                self._in_ancestor(up_source, common, t))

    @classmethod
    def of(cls, transforms, dropped=()):
        """From describe_bag's transforms [(parent, child, t, pose, static)], less `dropped`
        edges."""
        timeline, dropped = cls(), set(dropped)
        for parent, child, t, pose, static in transforms:
            if (parent, child) not in dropped:
                timeline.add(parent, child, t, pose, static)
        return timeline


# ------------------------------------------------------------------ frames and topics

def _frame(name):
    return (name or "").lstrip("/")


def detect(desc, scan_topic=None, odom_frame=None, base_frame=None):
    """The scan topic, laser, base and odom frames of a bag description (describe_bag's
    dict) and the tf edges not to play; UsageError when the bag cannot be replayed.

    The laser frame is the scans' header frame; from it the tf tree is climbed: the base is
    the child of the first edge on /tf that moves (the odometry), the odom frame its parent.
    --scan-topic, --odom-frame and --base-frame override."""
    notes = []
    topics = desc["topics"]
    scans = sorted(t for t, info in topics.items() if info["type"] == SCAN_TYPE)
    if scan_topic:
        if scan_topic not in topics:
            raise UsageError("--scan-topic %s is not in %s (scan topics: %s)"
                             % (scan_topic, desc["path"], ", ".join(scans) or "none"))
        if topics[scan_topic]["type"] != SCAN_TYPE:
            raise UsageError("--scan-topic %s is a %s, not a %s" % (
                scan_topic, topics[scan_topic]["type"], SCAN_TYPE))
    elif not scans:
        raise UsageError("%s has no %s topic (topics: %s)" % (
            desc["path"], SCAN_TYPE, ", ".join(sorted(topics)) or "none"))
    elif len(scans) > 1:
        raise UsageError("%s has %d laser scan topics (%s): pick one with --scan-topic"
                         % (desc["path"], len(scans), ", ".join(scans)))
    else:
        scan_topic = scans[0]
    frames = desc["scans"].get(scan_topic, {}).get("frames", {})
    if not frames:
        raise UsageError("%s: no scan on %s" % (desc["path"], scan_topic))
    if len(frames) > 1 or "" in frames:
        raise UsageError("the scans on %s have the frame(s) %s: one laser frame is needed"
                         % (scan_topic, ", ".join("'%s'" % f for f in sorted(frames))))
    laser = next(iter(frames))
    tf = desc["tf"]
    if not any(not info["static"] for info in tf.values()):
        raise UsageError("%s has no /tf transforms: the odometry (odom -> base) must be on /tf"
                         % desc["path"])
    parents = {}
    for p, c in sorted(tf):
        parents.setdefault(c, []).append(p)
    if laser not in parents and laser not in {p for p, _ in tf}:
        raise UsageError("the scans' frame '%s' is on neither /tf nor /tf_static of %s"
                         % (laser, desc["path"]))
    chain = [laser]
    while chain[-1] in parents:
        options = parents[chain[-1]]
        if len(options) > 1:
            if odom_frame in options:
                options = [odom_frame]
            else:
                raise UsageError("the frame '%s' has %d parents in the bag's tf (%s): name the "
                                 "odometry frame with --odom-frame" % (
                                     chain[-1], len(options), ", ".join(options)))
        if options[0] in chain:
            raise UsageError("the bag's tf has a loop through '%s'" % options[0])
        chain.append(options[0])
    shown = " -> ".join(chain)
    for flag, frame in (("--base-frame", base_frame), ("--odom-frame", odom_frame)):
        if frame is not None and frame not in chain:
            raise UsageError("%s %s is not on the laser's branch of the bag's tf (%s)"
                             % (flag, frame, shown))
    def edge(i):
        return tf[(chain[i + 1], chain[i])]
    lowest = chain.index(base_frame) if base_frame is not None else 0
    moving = [i for i in range(lowest, len(chain) - 1)
              if not edge(i)["static"] and edge(i)["moving"]]
    dynamic = [i for i in range(lowest, len(chain) - 1) if not edge(i)["static"]]
    if odom_frame is not None:
        i = chain.index(odom_frame)
        if i == 0:
            raise UsageError("--odom-frame %s is the laser's own frame" % odom_frame)
        base_frame = chain[i - 1] if base_frame is None else base_frame
    elif base_frame is not None and not dynamic:
        if lowest + 1 >= len(chain):
            raise UsageError("--base-frame %s has no parent in the bag's tf (%s)"
                             % (base_frame, shown))
        odom_frame = chain[lowest + 1]
    else:
        if not dynamic:
            raise UsageError("no odometry: nothing on /tf of %s connects the laser frame to a "
                             "parent (%s, all static)" % (desc["path"], shown))
        if not moving:
            notes.append("the odometry on /tf never moves")
        i = (moving or dynamic)[0]
        odom_frame = chain[i + 1]
        base_frame = chain[i] if base_frame is None else base_frame
    if chain.index(odom_frame) <= chain.index(base_frame):
        raise UsageError("--odom-frame %s is not above --base-frame %s in the bag's tf (%s)"
                         % (odom_frame, base_frame, shown))
    if tf[(chain[chain.index(base_frame) + 1], base_frame)]["static"] and \
            chain.index(odom_frame) == chain.index(base_frame) + 1:
        notes.append("%s -> %s is on /tf_static: the odometry never moves" % (odom_frame,
                                                                              base_frame))
    i_odom = chain.index(odom_frame)
    kept = {(chain[i + 1], chain[i]) for i in range(i_odom)}
    below = set(chain[:i_odom])
    dropped = sorted(e for e in tf if (e[1] in below and e not in kept) or e[1] in chain[i_odom:])
    if dropped:
        notes.append("not played (they would clash with the localiser's map -> %s): %s"
                     % (odom_frame, ", ".join("%s -> %s" % e for e in dropped)))
    return {"scan_topic": scan_topic, "laser_frame": laser, "base_frame": base_frame,
            "odom_frame": odom_frame, "chain": chain, "dropped": dropped, "notes": notes}


def reference_topic(desc, requested):
    """The reference topic to use: `requested`, or /ground_truth when the bag has it."""
    topics = desc["topics"]
    candidates = sorted(t for t, info in topics.items() if info["type"] in REFERENCE_TYPES)
    if requested is None:
        if DEFAULT_REFERENCE in topics and topics[DEFAULT_REFERENCE]["type"] in REFERENCE_TYPES:
            return DEFAULT_REFERENCE
        raise UsageError("%s has no %s: give --reference TOPIC or FILE.tum (pose topics in the "
                         "bag: %s)" % (desc["path"], DEFAULT_REFERENCE,
                                       ", ".join(candidates) or "none"))
    if requested not in topics:
        raise UsageError("--reference %s is not a topic of %s (pose topics: %s) nor a file"
                         % (requested, desc["path"], ", ".join(candidates) or "none"))
    if topics[requested]["type"] not in REFERENCE_TYPES:
        raise UsageError("--reference %s is a %s, not one of %s" % (
            requested, topics[requested]["type"], ", ".join(REFERENCE_TYPES)))
    return requested


# ------------------------------------------------------------------ scoring

def estimate_at(outputs, t, odom_at, stamps=None):
    """The localiser's estimate at t from its published poses `outputs` [(stamp, pose)]
    (sorted; `stamps` their stamps): the pose at t, or the last one before t carried forward
    by the odometry odom_at(t) (odom <- base); None before the first."""
    stamps = [s for s, _ in outputs] if stamps is None else stamps
    i = bisect.bisect_right(stamps, t + STAMP_EPS)
    if i == 0:
        return None
    stamp, pose = outputs[i - 1]
    if abs(stamp - t) <= STAMP_EPS:
        return pose
    then, now = odom_at(stamp), odom_at(t)
    if then is None or now is None:
        return pose
    return compose(pose, metrics.relative(then, now))


def samples_for(times, reference, max_dt, outputs, odom_at):
    """metrics.py samples (t, reference, estimate or None) at each of `times` that the
    reference covers."""
    out, stamps = [], [s for s, _ in outputs]
    for t in times:
        truth = reference.at(t, max_dt)
        if truth is not None:
            out.append((t, truth, estimate_at(outputs, t, odom_at, stamps)))
    return out


def metrics_row(localiser, samples, t0, **extra):
    """One row of replay.csv: the metrics (docs/replay.md) of `samples`, first_fix_s in s
    from t0; `extra` columns (cpu_s, updates, ...) as given."""
    scored = [(truth, est) for _, truth, est in samples if est is not None]
    rmse, max_err = metrics.error_stats(samples)
    errors = [metrics.pos_error(truth, est) for truth, est in scored]
    yaw = [metrics.yaw_error(truth, est) for truth, est in scored]
    final_xy, final_yaw = metrics.final_errors(samples)
    fix = metrics.localise_time(samples, FIX_XY, FIX_YAW, FIX_HOLD, t0=t0)
    after_fix = None if fix is None else metrics.error_stats(
        [s for s in samples if s[0] >= t0 + fix - STAMP_EPS])[0]
    row = {c: None for c in COLUMNS}
    row.update(localiser=localiser, estimates=len(scored), rmse_pos_m=rmse, max_pos_err_m=max_err,
               mean_pos_m=sum(errors) / len(errors) if errors else None,
               rmse_yaw_rad=math.sqrt(sum(e * e for e in yaw) / len(yaw)) if yaw else None,
               within_25cm=(sum(e <= WITHIN_M for e in errors) / len(errors)) if errors else None,
               first_fix_s=fix, rmse_after_fix_m=after_fix, final_pos_err_m=final_xy,
               final_yaw_err_rad=final_yaw)
    row.update(extra)
    return row


def format_cell(column, value):
    return _results_cell(column, value, TEXT_COLUMNS, INT_COLUMNS, 4)


def write_csv(path, rows):
    _write_atomically(path, COLUMNS, [{c: format_cell(c, r.get(c)) for c in COLUMNS}
                                      for r in rows])


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for c in COLUMNS:
            if c in TEXT_COLUMNS or c not in r:
                continue
            r[c] = None if r[c] == "" else (int(r[c]) if c in INT_COLUMNS else float(r[c]))
    return rows


# ------------------------------------------------------------------ the bag

def _planar_transform(tr):
    t, q = tr.transform.translation, tr.transform.rotation
    return (t.x, t.y, metrics.yaw_of(q))


def _planar_pose(msg, msg_type):
    if msg_type == "geometry_msgs/PoseStamped":
        p = msg.pose
        return (p.position.x, p.position.y, metrics.yaw_of(p.orientation))
    return metrics.pose_of(msg)


def describe_bag(path, reference_topics=None):
    """What replay needs to know of a bag, read in one pass: topics, scan frames and stamps,
    the tf edges (static, moving) and their planar transforms, and the poses of the topics in
    `reference_topics` (None: of every pose topic)."""
    try:
        import rosbag
    except ImportError as e:
        raise UsageError("no rosbag Python module (%s): run /usr/bin/python3, with ROS" % e)
    try:
        bag = rosbag.Bag(path)
    except rosbag.ROSBagUnindexedException:
        raise UsageError("--bag %s: the bag is not indexed (its recording was cut short?): "
                         "run `rosbag reindex %s` first" % (path, path))
    except (rosbag.ROSBagException, OSError, ValueError) as e:
        raise UsageError("--bag %s: not a readable ROS 1 bag: %s" % (path, e))
    with bag:
        info = bag.get_type_and_topic_info()
        topics = {t: {"type": v.msg_type, "count": v.message_count}
                  for t, v in info.topics.items()}
        if not topics:
            raise UsageError("--bag %s: the bag is empty" % path)
        scan_topics = [t for t, v in topics.items() if v["type"] == SCAN_TYPE]
        pose_topics = [t for t, v in topics.items() if v["type"] in REFERENCE_TYPES and
                       (reference_topics is None or t in reference_topics)]
        desc = {"path": path, "start": bag.get_start_time(), "end": bag.get_end_time(),
                "messages": bag.get_message_count(), "topics": topics, "scans": {}, "tf": {},
                "poses": {}, "transforms": [], "static": {}}
        for t in scan_topics:
            desc["scans"][t] = {"frames": {}, "stamps": [], "bag_times": []}
        for t in pose_topics:
            desc["poses"][t] = {"type": topics[t]["type"], "frames": set(), "children": set(),
                                "samples": []}
        first_value = {}
        wanted = scan_topics + pose_topics + [t for t in ("/tf", "/tf_static") if t in topics]
        for topic, msg, stamp in bag.read_messages(topics=wanted):
            if topic in ("/tf", "/tf_static"):
                static = topic == "/tf_static"
                for tr in msg.transforms:
                    key = (_frame(tr.header.frame_id), _frame(tr.child_frame_id))
                    pose = _planar_transform(tr)
                    edge = desc["tf"].setdefault(key, {"static": static, "moving": False,
                                                       "count": 0})
                    edge["count"] += 1
                    if static:
                        desc["static"].setdefault(key, tr)
                    elif key not in first_value:
                        first_value[key] = pose
                    elif not edge["moving"] and (
                            abs(pose[0] - first_value[key][0]) > MOVING_EPS or
                            abs(pose[1] - first_value[key][1]) > MOVING_EPS or
                            abs(metrics.angle_diff(pose[2], first_value[key][2])) > MOVING_EPS):
                        edge["moving"] = True
                    desc["transforms"].append((key[0], key[1], tr.header.stamp.to_sec(), pose,
                                               static))
            elif topic in desc["scans"]:
                s = desc["scans"][topic]
                frame = _frame(msg.header.frame_id)
                s["frames"][frame] = s["frames"].get(frame, 0) + 1
                s["stamps"].append(msg.header.stamp.to_sec())
                s["bag_times"].append(stamp.to_sec())
            else:
                p = desc["poses"][topic]
                p["frames"].add(_frame(msg.header.frame_id))
                p["children"].add(_frame(getattr(msg, "child_frame_id", "")))
                p["samples"].append((msg.header.stamp.to_sec(), _planar_pose(msg, p["type"])))
    return desc


# ------------------------------------------------------------------ processes

def cpu_seconds(pid):
    """User + system CPU seconds of a process (/proc/PID/stat, fields 14 and 15)."""
    try:
        with open("/proc/%d/stat" % pid) as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class Processes:
    """Child processes, each in a session (process group) of its own, logged to files; all
    stopped by stop(), SIGINT first, SIGKILL when that does not end them."""

    def __init__(self, log_dir, env):
        self.log_dir, self.env = log_dir, env
        self.procs = []

    def start(self, name, cmd):
        log = open(os.path.join(self.log_dir, name + ".log"), "w")
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=self.env,
                                start_new_session=True)
        self.procs.append((name, proc, log))
        return proc

    def check(self):
        for name, proc, _ in self.procs:
            if proc.poll() is not None:
                raise RuntimeError("%s exited with code %d: %s" % (name, proc.returncode,
                                                                   self.tail(name)))

    def tail(self, name, lines=3):
        try:
            with open(os.path.join(self.log_dir, name + ".log"), errors="replace") as f:
                text = [l.strip() for l in f.read().strip().splitlines() if l.strip()]
        except OSError:
            return ""
        return " | ".join(text[-lines:])

    def stop(self):
        for sig, grace in ((signal.SIGINT, 5.0), (signal.SIGKILL, 5.0)):
            running = [p for _, p, _ in self.procs if p.poll() is None]
            for proc in running:
                try:
                    os.killpg(proc.pid, sig)
                except ProcessLookupError:
                    pass
            end = time.time() + grace
            for proc in running:
                try:
                    proc.wait(timeout=max(0.0, end - time.time()))
                except subprocess.TimeoutExpired:
                    pass
        for _, _, log in self.procs:
            log.close()
        self.procs = []


def _wait(condition, timeout, what, procs=None, period=0.02):
    end = time.time() + timeout
    while not condition():
        if procs is not None:
            procs.check()
        if time.time() > end:
            raise RuntimeError("timed out (%.0f s) waiting for %s" % (timeout, what))
        time.sleep(period)


class Recorder:
    """The localisers' outputs as they come: published poses, the last ~status, the MCL's
    map -> odom on tf (its sign of life on a scan it did not update on), their log lines."""

    def __init__(self, localisers, global_frame, odom_frame):
        import rospy
        from geometry_msgs.msg import PoseWithCovarianceStamped
        from rosgraph_msgs.msg import Log
        from tf2_msgs.msg import TFMessage
        from whereami.msg import LocaliserStatus
        self.cond = threading.Condition()
        self.localisers, self.global_frame, self.odom_frame = localisers, global_frame, odom_frame
        self.outputs = {n: [] for n in localisers}
        self.status = {n: None for n in localisers}
        self.map_odom_stamp = -math.inf
        self.map_line = {n: None for n in localisers}
        self.log_sub = rospy.Subscriber("/rosout", Log, self._on_log, queue_size=200)
        self.tf_sub = rospy.Subscriber("/tf", TFMessage, self._on_tf, queue_size=1000,
                                       tcp_nodelay=True)
        self.pose_subs = [rospy.Subscriber(POSE_TOPICS[n], PoseWithCovarianceStamped,
                                           self._on_pose, callback_args=n, queue_size=100,
                                           tcp_nodelay=True) for n in localisers]
        self.status_subs = [rospy.Subscriber("/%s/status" % n, LocaliserStatus, self._on_status,
                                             callback_args=n, queue_size=100, tcp_nodelay=True)
                            for n in localisers]

    def _on_log(self, msg):
        for n in self.localisers:
            if msg.name == "/" + n and msg.msg.startswith(n + ": map "):
                with self.cond:
                    self.map_line[n] = msg.msg
                    self.cond.notify_all()

    def _on_tf(self, msg):
        for tr in msg.transforms:
            if _frame(tr.header.frame_id) == self.global_frame and \
                    _frame(tr.child_frame_id) == self.odom_frame:
                with self.cond:
                    self.map_odom_stamp = max(self.map_odom_stamp, tr.header.stamp.to_sec())
                    self.cond.notify_all()

    def _on_pose(self, msg, name):
        with self.cond:
            self.outputs[name].append((msg.header.stamp.to_sec(), metrics.pose_of(msg)))
            self.cond.notify_all()

    def _on_status(self, msg, name):
        with self.cond:
            self.status[name] = msg
            self.cond.notify_all()

    def skipped(self, name):
        s = self.status[name]
        return s.skipped_scans if s is not None else 0

    def answered(self, name, stamp, skipped_before, tf_offset):
        """Has `name` processed the scan stamped `stamp` (call with self.cond held)?"""
        out = self.outputs[name]
        if out and out[-1][0] >= stamp - STAMP_EPS:
            return True
        if name == "mcl" and self.map_odom_stamp >= stamp + tf_offset - 1e-4:
            return True
        return self.skipped(name) > skipped_before

    def poses(self, name):
        """The published poses, sorted, the last one at each stamp."""
        with self.cond:
            by_stamp = {}
            for stamp, pose in self.outputs[name]:
                by_stamp[stamp] = pose
        return sorted(by_stamp.items())


class Progress:
    def __init__(self, total):
        self.total, self.done, self.next_report = total, 0, 0.1
        self.t0 = time.time()
        self.bar = terminal_bar(total, "scan")

    def update(self, bag_t):
        self.done += 1
        if self.bar is not None:
            self.bar.update(1)
        elif self.done / self.total >= self.next_report - 1e-9 or self.done == self.total:
            print("replay: %3.0f %% (%d/%d scans, bag t = %.1f s, %.1f s wall)" % (
                100.0 * self.done / self.total, self.done, self.total, bag_t,
                time.time() - self.t0), flush=True)
            while self.next_report <= self.done / self.total + 1e-9:
                self.next_report += 0.1

    def close(self):
        if self.bar is not None:
            self.bar.close()


# ------------------------------------------------------------------ the run

def localiser_params(name, plan):
    """The node's private parameters: its shipped config, the bag's frames, the start, then
    the user's --set."""
    with open(os.path.join(package_dir(), "config", name + ".yaml")) as f:
        params = yaml.safe_load(f)
    params.update(odom_frame_id=plan["odom_frame"], base_frame_id=plan["base_frame"],
                  global_frame_id=plan["global_frame"], use_map_topic=True)
    params[TF_FLAGS[name]] = name == "mcl" or "mcl" not in plan["localisers"]
    if name == "mcl":
        params["seed"] = plan["seed"]
    else:
        params.update(world="", initial_pose_world="")
    x, y, yaw = plan["start_pose"] or (0.0, 0.0, 0.0)
    params.update(initial_pose_x=float(x), initial_pose_y=float(y), initial_pose_a=float(yaw),
                  initial_cov_xx=INITIAL_STDDEV_XY ** 2, initial_cov_yy=INITIAL_STDDEV_XY ** 2,
                  initial_cov_aa=INITIAL_STDDEV_YAW ** 2)
    params.update(plan["set"].get(name, {}))
    return params


def run_live(plan, work):
    """Play the bag into the localisers on a ROS master of their own; returns {name: {poses,
    cpu_s, updates, skipped, unanswered}} and the play's wall time."""
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI="http://127.0.0.1:%d" % port, ROS_IP="127.0.0.1",
               ROS_HOME=work, PATH="/usr/bin:/bin:" + os.environ.get("PATH", ""))
    env.pop("ROS_HOSTNAME", None)
    os.environ.update({k: env[k] for k in ("ROS_MASTER_URI", "ROS_IP", "ROS_HOME")})
    os.environ.pop("ROS_HOSTNAME", None)
    log_dir = os.path.join(work, "logs")
    os.makedirs(log_dir, exist_ok=True)
    procs = Processes(log_dir, env)
    try:
        return _run_stack(plan, procs, port)
    finally:
        release_port(port)
        try:
            import rospy
            rospy.signal_shutdown("replay done")
        except ImportError:
            pass
        procs.stop()


def _executable(name):
    """The path of one of our nodes, as rosrun finds it (without rosrun's slow search)."""
    import roslib.packages
    found = roslib.packages.find_node("whereami", name)
    if not found:
        raise RuntimeError("no whereami executable '%s': build and source the workspace" % name)
    return found[0]


def _start_stack(plan, procs, port):
    """The master, the map_server and the localiser(s), their parameters set; returns the
    Recorder once the localisers have loaded the map (and, with --global, spread their
    particles)."""
    import rosgraph
    import rospy
    from std_srvs.srv import Empty

    names = plan["localisers"]
    procs.start("rosmaster", ["rosmaster", "--core", "-p", str(port)])
    master = rosgraph.Master("/replay")

    def master_up():
        try:
            master.getPid()
            return True
        except Exception:  # noqa: BLE001 - any failure means "not yet"
            return False
    _wait(master_up, 30.0, "the ROS master on port %d" % port, procs)
    master.setParam("/use_sim_time", True)
    rospy.init_node("replay", disable_signals=True)
    rec = Recorder(names, plan["global_frame"], plan["odom_frame"])
    for n in names:
        rospy.set_param("/" + n, localiser_params(n, plan))
    procs.start("map_server", [_executable("map_server"), plan["map"], "__name:=map_server",
                               "_frame_id:=" + plan["global_frame"]])
    for n in names:
        procs.start(n, [_executable(n), "__name:=" + n, "scan:=" + plan["scan_topic"]])
    try:
        _wait(lambda: all(rec.map_line[n] for n in names), 60.0, "the localisers to load the "
              "map", procs)
    except RuntimeError:
        plan["notes"].append("no 'map' log line from %s within 60 s: cpu_s may include the "
                             "map's loading" % ", ".join(n for n in names if not rec.map_line[n]))
    if plan["global"]:
        rospy.wait_for_service("/global_localization", timeout=30.0)
        call = rospy.ServiceProxy("/global_localization", Empty)

        def global_started():
            try:
                call()
                return True
            except rospy.ServiceException:  # no map yet
                return False
        _wait(global_started, 30.0, "global_localization to succeed", procs, period=0.5)
    return rec


class Player:
    """The bag's /clock, /tf (less the dropped edges, batched up to each scan), /tf_static
    (all of it, latched, first) and scans, each scan once the odometry has reached its stamp
    and the next only when every localiser has answered it or --scan-timeout has passed."""

    def __init__(self, plan, rec, procs):
        import rospy
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import LaserScan
        from tf2_msgs.msg import TFMessage
        self.plan, self.rec, self.procs = plan, rec, procs
        self.names = plan["localisers"]
        self.messages = (rospy.Time, Clock, TFMessage)
        self.clock = rospy.Publisher("/clock", Clock, queue_size=1000, tcp_nodelay=True)
        self.tf = rospy.Publisher("/tf", TFMessage, queue_size=1000, tcp_nodelay=True)
        self.static = rospy.Publisher("/tf_static", TFMessage, queue_size=10, latch=True)
        self.scans = rospy.Publisher(plan["scan_topic"], LaserScan, queue_size=100,
                                     tcp_nodelay=True)
        self.dropped = set(plan["dropped"])
        chain = plan["chain"]
        self.odom_edge = (plan["odom_frame"], chain[chain.index(plan["odom_frame"]) - 1])
        self.tf_offset = float(rospy.get_param("/mcl/transform_tolerance", 0.1)) \
            if "mcl" in self.names else 0.0
        self.buffered, self.bag_t, self.clock_t = [], -math.inf, -math.inf
        self.odom_stamp, self.first = -math.inf, True
        self.unanswered = {n: 0 for n in self.names}
        self.progress = None

    def wait_for_subscribers(self):
        n = len(self.names)
        _wait(lambda: (self.scans.get_num_connections() >= n and
                       self.tf.get_num_connections() > n and  # and the recorder
                       self.clock.get_num_connections() >= n and
                       self.static.get_num_connections() >= n and
                       all(s.get_num_connections() > 0 for s in self.rec.pose_subs)),
              30.0, "the localisers to subscribe", self.procs)

    def _flush(self):
        Time, Clock, TFMessage = self.messages
        if self.buffered:
            self.tf.publish(TFMessage(transforms=self.buffered))
            self.buffered = []
        if self.bag_t > self.clock_t:
            self.clock_t = self.bag_t
            self.clock.publish(Clock(clock=Time.from_sec(self.bag_t)))

    def _answered_all(self, stamp, skipped):
        return [n for n in self.names
                if not self.rec.answered(n, stamp, skipped[n], self.tf_offset)]

    def _release(self, scan):
        self._flush()
        stamp = scan.header.stamp.to_sec()
        rec = self.rec
        with rec.cond:
            skipped = {n: rec.skipped(n) for n in self.names}
        tries, timeout = (5, max(self.plan["scan_timeout"], 3.0)) if self.first \
            else (1, self.plan["scan_timeout"])
        for _ in range(tries):
            self.scans.publish(scan)
            end = time.time() + timeout
            with rec.cond:
                while self._answered_all(stamp, skipped) and time.time() < end:
                    rec.cond.wait(min(0.05, max(0.0, end - time.time())))
                late = self._answered_all(stamp, skipped)
            self.procs.check()
            if not late:
                break
        if self.first and late:
            raise RuntimeError("%s did not answer the first scan (t = %.3f s) within %.0f s: "
                               "see the log(s)" % (", ".join(late), stamp, tries * timeout))
        for n in late:
            self.unanswered[n] += 1
        self.first = False
        self.progress.update(stamp)

    def play(self):
        """Returns the wall time it took."""
        import rosbag
        Time, _, TFMessage = self.messages
        plan = self.plan
        static = [tr for key, tr in sorted(plan["static"].items()) if key not in self.dropped]
        self.static.publish(TFMessage(transforms=static))
        in_span, last = set(plan["scan_times"]), plan["scan_times"][-1]
        start = Time.from_sec(max(plan["bag_start"], plan["first_scan_bag_time"] - TF_LEAD_S))
        self.progress = Progress(len(plan["scan_times"]))
        wall0, pending = time.time(), None
        try:
            with rosbag.Bag(plan["bag"]) as bag:
                for topic, msg, t in bag.read_messages(topics=["/tf", plan["scan_topic"]],
                                                       start_time=start):
                    self.bag_t = t.to_sec()
                    if topic == "/tf":
                        for tr in msg.transforms:
                            edge = (_frame(tr.header.frame_id), _frame(tr.child_frame_id))
                            if edge in self.dropped:
                                continue
                            self.buffered.append(tr)
                            if edge == self.odom_edge:
                                self.odom_stamp = max(self.odom_stamp, tr.header.stamp.to_sec())
                        if len(self.buffered) >= TF_BATCH:
                            self._flush()
                        if pending is not None and \
                                self.odom_stamp >= pending.header.stamp.to_sec() - STAMP_EPS:
                            self._release(pending)
                            pending = None
                        continue
                    if pending is not None:
                        self._release(pending)
                        pending = None
                    stamp = msg.header.stamp.to_sec()
                    if stamp > last:
                        break
                    if stamp not in in_span:
                        continue
                    if self.odom_stamp >= stamp - STAMP_EPS:
                        self._release(msg)
                    else:
                        pending = msg
            if pending is not None:
                self._release(pending)
            self._flush()
            time.sleep(ANSWER_GRACE_S)
        finally:
            self.progress.close()
        return time.time() - wall0


def _run_stack(plan, procs, port):
    rec = _start_stack(plan, procs, port)
    player = Player(plan, rec, procs)
    player.wait_for_subscribers()
    pids = {name: proc.pid for name, proc, _ in procs.procs if name in plan["localisers"]}
    cpu0 = {name: cpu_seconds(pid) for name, pid in pids.items()}
    play_wall = player.play()
    out = {}
    for name, pid in pids.items():
        c1 = cpu_seconds(pid)
        out[name] = {"cpu_s": None if c1 is None or cpu0[name] is None else c1 - cpu0[name],
                     "poses": rec.poses(name), "unanswered": player.unanswered[name]}
    procs.check()
    with rec.cond:
        for name in out:
            status = rec.status[name]
            out[name]["updates"] = status.updates if status is not None else 0
            out[name]["skipped"] = status.skipped_scans if status is not None else 0
    return out, play_wall


# ------------------------------------------------------------------ outputs

def _fmt(value, decimals=3, unit=""):
    return "\u2014" if value is None else "%.*f%s" % (decimals, value, unit)


def markdown(plan, rows, play_wall):
    d = plan
    frames = "laser `%s`, base `%s`, odom `%s`, global `%s`" % (
        d["laser_frame"], d["base_frame"], d["odom_frame"], d["global_frame"])
    mount = d["mount"]
    start = ("global localisation (`global_localization` service) before the first scan"
             if d["global"] else "tracking: initial pose = the reference at the first scan, "
             "(%.3f, %.3f, %.3f), σ %.2f m / %.2f rad" % (d["start_pose"] + (
                 INITIAL_STDDEV_XY, INITIAL_STDDEV_YAW)))
    lines = ["# Replay of %s" % os.path.basename(d["bag"]), "",
             "| | |", "|---|---|",
             "| bag | `%s`: %.1f s (t = %.2f .. %.2f s), %d messages |" % (
                 d["bag"], d["bag_end"] - d["bag_start"], d["bag_start"], d["bag_end"],
                 d["messages"]),
             "| map | `%s` |" % d["map"],
             "| scans | `%s`: %d in the bag, %d played (t = %.2f .. %.2f s), %d scored |" % (
                 d["scan_topic"], d["scans_in_bag"], len(d["scan_times"]), d["scan_times"][0],
                 d["scan_times"][-1], len(d["scored_times"])),
             "| frames | %s; tf branch %s |" % (frames, " → ".join(
                 "`%s`" % f for f in d["chain"])),
             "| odometry | `/tf` %s → %s |" % (d["odom_frame"], d["base_frame"]),
             "| laser mount | %s → %s: x %.3f m, y %.3f m, yaw %.3f rad |" % (
                 d["base_frame"], d["laser_frame"], mount[0], mount[1], mount[2]) if mount
             else "| laser mount | not found in the bag's tf |",
             "| reference | %s |" % d["reference_text"],
             "| start | %s |" % start,
             "| localisers | %s |" % ", ".join(
                 "%s (`config/%s.yaml`%s%s)" % (
                     n, n, ", seed %d" % d["seed"] if n == "mcl" else "",
                     "".join(", %s=%s" % kv for kv in sorted(d["set"].get(n, {}).items())))
                 for n in d["localisers"]),
             "| played | on sim time, each scan once every localiser had answered the one "
             "before; %.1f s of wall time for %.1f s of bag (%.0f×) |" % (
                 play_wall, d["scan_times"][-1] - d["scan_times"][0],
                 (d["scan_times"][-1] - d["scan_times"][0]) / max(play_wall, 1e-9)),
             "", "## Results", "",
             "| localiser | estimates | RMSE (m) | mean (m) | max (m) | yaw RMSE (rad) | "
             "within 0.25 m | first fix (s) | RMSE after it (m) | CPU (s) | updates | "
             "skipped |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append("| %s | %d | %s | %s | %s | %s | %s | %s | %s | %s | %d | %d |" % (
            r["localiser"], r["estimates"], _fmt(r["rmse_pos_m"]), _fmt(r["mean_pos_m"]),
            _fmt(r["max_pos_err_m"]), _fmt(r["rmse_yaw_rad"]),
            _fmt(None if r["within_25cm"] is None else 100 * r["within_25cm"], 1, " %"),
            _fmt(r["first_fix_s"], 1), _fmt(r["rmse_after_fix_m"]), _fmt(r["cpu_s"], 2),
            r["updates"], r["skipped_scans"]))
    lines += ["", "Estimates are scored at every played scan's stamp: the published pose where "
              "the localiser updated, else its last one carried by the odometry; the reference "
              "interpolated to the stamp (or its nearest sample) within %.3f s. First fix: s "
              "from the first scan until the estimate is within %.2f m and %.2f rad of the "
              "reference and stays so for %.0f s. CPU: the localiser process's user + system "
              "seconds over the play (docs/replay.md)." % (d["max_dt"], FIX_XY, FIX_YAW,
                                                          FIX_HOLD)]
    notes = list(d["notes"])
    for r in rows:
        if r.get("unanswered_scans"):
            notes.append("%s had not answered %d scan(s) within %.1f s of wall time (played on "
                         "regardless)" % (r["localiser"], r["unanswered_scans"],
                                          d["scan_timeout"]))
    if notes:
        lines += ["", "## Notes", ""] + ["- %s" % n for n in notes]
    return "\n".join(lines) + "\n"


def plot(path, plan, reference, estimates, map_yaml):
    """trajectory.png: the reference and each localiser's estimates over the map."""
    from whereami_tools import report
    colours = {"mcl": "#1f77b4", "ekf": "#ff7f0e"}
    figure = report._new_figure(9.0, 7.5)
    axes = figure.add_subplot(1, 1, 1)
    try:
        m = report.load_map(map_yaml)
        axes.imshow(m["image"], cmap="gray", vmin=0, vmax=255, origin="upper",
                    extent=m["extent"], interpolation="nearest", zorder=0)
    except (OSError, ValueError) as e:
        plan["notes"].append("the map could not be drawn: %s" % e)
        m = None
    t0, t1 = plan["scan_times"][0], plan["scan_times"][-1]
    ref = [p for t, p in zip(reference.times, reference.poses) if t0 - 1 <= t <= t1 + 1]
    xs, ys = [p[0] for p in ref], [p[1] for p in ref]
    axes.plot(xs, ys, "-", color="k", linewidth=1.2, label="reference", zorder=2)
    for name, samples in estimates.items():
        est = [e for _, _, e in samples if e is not None]
        axes.plot([e[0] for e in est], [e[1] for e in est], ".-", color=colours.get(name, "g"),
                  linewidth=0.6, markersize=2.5, alpha=0.85, label=name, zorder=3)
        xs += [e[0] for e in est]
        ys += [e[1] for e in est]
    if ref:
        axes.plot(ref[0][0], ref[0][1], "o", color="k", markersize=7, zorder=4, label="start")
    if xs:
        margin = 2.0
        x0, x1, y0, y1 = min(xs) - margin, max(xs) + margin, min(ys) - margin, max(ys) + margin
        if m is not None:
            x0, x1 = max(x0, m["extent"][0]), min(x1, m["extent"][1])
            y0, y1 = max(y0, m["extent"][2]), min(y1, m["extent"][3])
        axes.set_xlim(x0, x1)
        axes.set_ylim(y0, y1)
    axes.set_aspect("equal")
    axes.legend(loc="best", fontsize="small")
    axes.set_xlabel("x (m, %s)" % plan["global_frame"])
    axes.set_ylabel("y (m, %s)" % plan["global_frame"])
    axes.set_title("%s: reference and estimates" % os.path.basename(plan["bag"]))
    axes.grid(True, alpha=0.3)
    return report._save(figure, path)


# ------------------------------------------------------------------ the command

def parse_set(items, localisers):
    """--set LOCALISER.NAME=VALUE (VALUE read as YAML) into {localiser: {name: value}}."""
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        name, dot, param = key.partition(".")
        if not sep or not dot or not param:
            raise UsageError("--set %s: expected LOCALISER.NAME=VALUE, e.g. mcl.odom_alpha1=0.05"
                             % item)
        if name not in LOCALISERS:
            raise UsageError("--set %s: the localiser must be mcl or ekf" % item)
        with open(os.path.join(package_dir(), "config", name + ".yaml")) as f:
            known = yaml.safe_load(f)
        if param not in known:
            raise UsageError("--set %s: %s has no parameter '%s' (config/%s.yaml)"
                             % (item, name, param, name))
        try:
            out.setdefault(name, {})[param] = yaml.safe_load(value)
        except yaml.YAMLError:
            raise UsageError("--set %s: '%s' is not a value" % (item, value))
    return {n: v for n, v in out.items() if n in localisers}


def parser():
    ap = argparse.ArgumentParser(
        prog="whereami replay",
        description="Play a recorded bag into the MCL and/or the EKF and score them against a "
                    "reference (docs/replay.md).")
    ap.add_argument("--bag", required=True, help="a ROS 1 bag with a LaserScan topic and /tf")
    ap.add_argument("--map", required=True, help="a map_server YAML of the bag's place")
    ap.add_argument("--localiser", required=True, choices=("mcl", "ekf", "both"))
    ap.add_argument("--reference", metavar="TOPIC|FILE.tum",
                    help="an Odometry / PoseStamped / PoseWithCovarianceStamped topic of the "
                         "bag, or a TUM file (default: %s)" % DEFAULT_REFERENCE)
    ap.add_argument("--global", dest="global_", action="store_true",
                    help="start the MCL with global localisation instead of the reference's "
                         "first pose")
    ap.add_argument("--out", required=True, metavar="DIR")
    ap.add_argument("--scan-topic", help="the LaserScan topic (default: the bag's only one)")
    ap.add_argument("--odom-frame", help="default: the parent of the moving /tf edge above the "
                                         "laser")
    ap.add_argument("--base-frame", help="default: the child of that edge")
    ap.add_argument("--max-dt", type=float, default=0.1,
                    help="s between an estimate and the reference samples it is compared with")
    ap.add_argument("--scan-timeout", type=float, default=2.0,
                    help="s of wall time a localiser has to answer a scan before the next")
    ap.add_argument("--seed", type=int, default=1, help="the MCL's seed")
    ap.add_argument("--set", action="append", metavar="LOCALISER.NAME=VALUE",
                    help="a localiser parameter, e.g. mcl.odom_alpha1=0.05 (repeatable)")
    return ap


def _out_dir(path):
    out = os.path.abspath(path)
    if os.path.exists(out) and not os.path.isdir(out):
        raise UsageError("--out %s exists and is not a directory" % path)
    probe = out
    while not os.path.exists(probe):
        probe = os.path.dirname(probe)
    if not os.access(probe, os.W_OK | os.X_OK):
        raise UsageError("--out %s: %s is not writable" % (path, probe))
    return out


def plan_replay(a):
    """Everything the run needs, from the arguments and the bag; UsageError on bad input."""
    from whereami_tools.maps import GridMap, MapError
    for flag, value in (("--max-dt", a.max_dt), ("--scan-timeout", a.scan_timeout)):
        if not (math.isfinite(value) and value > 0):
            raise UsageError("%s must be > 0 (got %g)" % (flag, value))
    bag_path, map_path = os.path.abspath(a.bag), os.path.abspath(a.map)
    if not os.path.isfile(bag_path):
        raise UsageError("--bag %s: no such file" % a.bag)
    if not os.path.isfile(map_path):
        raise UsageError("--map %s: no such file" % a.map)
    try:
        GridMap.load(map_path)
    except MapError as e:
        raise UsageError("--map: %s" % e)
    out = _out_dir(a.out)
    localisers = list(LOCALISERS) if a.localiser == "both" else [a.localiser]
    notes = []
    if a.global_ and "ekf" in localisers:
        if a.localiser == "ekf":
            raise UsageError("--global: the EKF cannot localise globally (it tracks from a "
                             "pose); use --localiser mcl, or drop --global")
        localisers = ["mcl"]
        notes.append("--global: the EKF cannot localise globally; only the MCL was run")
    settings = parse_set(a.set, localisers)
    tum = a.reference is not None and (os.path.isfile(a.reference) or
                                       a.reference.lower().endswith((".tum", ".txt")))
    ref_topic = None
    if a.reference is not None and not tum:
        ref_topic = a.reference if a.reference.startswith("/") else "/" + a.reference
    if tum:
        if not os.path.isfile(a.reference):
            raise UsageError("--reference %s: no such file" % a.reference)
        reference = read_tum(a.reference)
    print("replay: reading %s (%.1f MB)" % (bag_path, os.path.getsize(bag_path) / 1e6),
          flush=True)
    desc = describe_bag(bag_path, [] if tum else [ref_topic or DEFAULT_REFERENCE])
    setup = detect(desc, a.scan_topic, a.odom_frame, a.base_frame)
    notes += setup["notes"]
    scan = desc["scans"][setup["scan_topic"]]
    if tum:
        check_overlap(reference, scan["stamps"], "--reference %s" % a.reference)
        global_frame = "map"
        reference_text = "`%s` (TUM), %d poses, t = %.2f .. %.2f s, taken in frame `map`" % (
            a.reference, len(reference), *reference.span())
    else:
        topic = reference_topic(desc, ref_topic)
        info = desc["poses"][topic]
        if not info["samples"]:
            raise UsageError("--reference %s: no message in the bag" % topic)
        reference = Trajectory(info["samples"], source=topic)
        check_overlap(reference, scan["stamps"], "the reference %s" % topic)
        frames = sorted(info["frames"] - {""})
        if len(frames) > 1:
            raise UsageError("the reference %s changes frame (%s)" % (topic, ", ".join(frames)))
        global_frame = frames[0] if frames else "map"
        children = sorted(info["children"] - {""})
        reference_text = "`%s` (%s, frame `%s`%s), %d poses, t = %.2f .. %.2f s" % (
            topic, info["type"], global_frame, ", child `%s`" % children[0] if children else "",
            len(reference), *reference.span())
        if children and children[0] != setup["base_frame"]:
            notes.append("the reference is the pose of `%s`, the localisers estimate `%s`'s"
                         % (children[0], setup["base_frame"]))
    if global_frame in setup["chain"][:setup["chain"].index(setup["odom_frame"]) + 1]:
        raise UsageError("the reference's frame '%s' is on the robot's own tf branch (%s)"
                         % (global_frame, " -> ".join(setup["chain"])))
    pairs = sorted(zip(scan["stamps"], scan["bag_times"]))
    played = [(s, b) for s, b in pairs if reference.at(s, a.max_dt) is not None]
    if not played:
        raise UsageError("no scan of %s is within --max-dt %g s of a reference pose"
                         % (setup["scan_topic"], a.max_dt))
    skipped_before = sum(1 for s, _ in pairs if s < played[0][0])
    skipped_after = sum(1 for s, _ in pairs if s > played[-1][0])
    if skipped_before or skipped_after:
        notes.append("scans outside the reference's span not played: %d before, %d after"
                     % (skipped_before, skipped_after))
    gaps = len([1 for s, _ in pairs if played[0][0] <= s <= played[-1][0]]) - len(played)
    if gaps:
        notes.append("%d scan(s) within the span but more than %g s from a reference pose were "
                     "played but not scored" % (gaps, a.max_dt))
    timeline = TfTimeline.of(desc["transforms"], setup["dropped"])
    first = played[0][0]
    mount = timeline.lookup(setup["base_frame"], setup["laser_frame"], first)
    return {"bag": bag_path, "map": map_path, "out": out, "localisers": localisers,
            "global": a.global_, "seed": a.seed, "set": settings, "max_dt": a.max_dt,
            "scan_timeout": a.scan_timeout, "notes": notes, "global_frame": global_frame,
            "scan_topic": setup["scan_topic"], "laser_frame": setup["laser_frame"],
            "base_frame": setup["base_frame"], "odom_frame": setup["odom_frame"],
            "chain": setup["chain"], "dropped": setup["dropped"], "static": desc["static"],
            "bag_start": desc["start"], "bag_end": desc["end"], "messages": desc["messages"],
            "scans_in_bag": len(pairs),
            "scan_times": [s for s, b in pairs if played[0][0] <= s <= played[-1][0]],
            "scored_times": [s for s, _ in played], "first_scan_bag_time": played[0][1],
            "start_pose": None if a.global_ else reference.at(first, a.max_dt),
            "reference": reference, "reference_text": reference_text, "timeline": timeline,
            "mount": mount}


def run(a):
    plan = plan_replay(a)
    try:
        for module in ("rospy", "rosgraph", "whereami.msg"):
            importlib.import_module(module)
    except ImportError as e:
        raise UsageError("ROS is not set up (%s): source install/setup.bash first" % e)
    wall0 = time.time()
    print("replay: %s: %d scans on %s (frames: laser %s, base %s, odom %s), reference %s, "
          "localiser(s) %s%s" % (os.path.basename(plan["bag"]), len(plan["scan_times"]),
                                 plan["scan_topic"], plan["laser_frame"], plan["base_frame"],
                                 plan["odom_frame"], plan["reference"].source,
                                 "+".join(plan["localisers"]),
                                 ", global start" if plan["global"] else ""), flush=True)
    work = tempfile.mkdtemp(prefix="whereami-replay-")
    try:
        results, play_wall = run_live(plan, work)
    except (KeyboardInterrupt, SystemExit):
        shutil.rmtree(work, ignore_errors=True)
        raise
    except Exception as e:  # noqa: BLE001 - a node that died, a timeout, a ROS error
        print("whereami replay: error: %s (logs kept in %s)" % (e, os.path.join(work, "logs")),
              file=sys.stderr)
        return 1
    timeline, odom, base = plan["timeline"], plan["odom_frame"], plan["base_frame"]

    def odom_at(t):
        return timeline.lookup(odom, base, t)
    wall = time.time() - wall0
    rows, estimates = [], {}
    t0 = plan["scored_times"][0]
    for name in plan["localisers"]:
        r = results[name]
        samples = samples_for(plan["scored_times"], plan["reference"], plan["max_dt"],
                              r["poses"], odom_at)
        estimates[name] = samples
        rows.append(metrics_row(name, samples, t0, cpu_s=r["cpu_s"], updates=r["updates"],
                                skipped_scans=r["skipped"],
                                scans=len(plan["scan_times"]), unanswered_scans=r["unanswered"],
                                start="global" if plan["global"] else "tracking", wall_s=wall))
    out = plan["out"]
    os.makedirs(out, exist_ok=True)
    plot(os.path.join(out, "trajectory.png"), plan, plan["reference"], estimates, plan["map"])
    write_csv(os.path.join(out, "replay.csv"), rows)
    from whereami_tools.report import _write_text_atomically
    _write_text_atomically(os.path.join(out, "replay.md"), markdown(plan, rows, play_wall))
    logs = os.path.join(out, "logs")
    shutil.rmtree(logs, ignore_errors=True)
    shutil.copytree(os.path.join(work, "logs"), logs)
    shutil.rmtree(work, ignore_errors=True)
    for r in rows:
        print("replay: %s: %d estimates, RMSE %s m, mean %s m, max %s m, yaw RMSE %s rad, "
              "within 0.25 m %s, first fix %s s (RMSE after it %s m), CPU %s s" % (
                  r["localiser"], r["estimates"], _fmt(r["rmse_pos_m"]), _fmt(r["mean_pos_m"]),
                  _fmt(r["max_pos_err_m"]), _fmt(r["rmse_yaw_rad"]),
                  _fmt(None if r["within_25cm"] is None else 100 * r["within_25cm"], 1, " %"),
                  _fmt(r["first_fix_s"], 1), _fmt(r["rmse_after_fix_m"]), _fmt(r["cpu_s"], 2)))
    print("replay: %.1f s of wall time (%.1f s playing); %s, %s, %s" % (
        wall, play_wall, os.path.join(out, "replay.csv"), os.path.join(out, "replay.md"),
        os.path.join(out, "trajectory.png")))
    return 0


def _terminate(signum, frame):
    raise KeyboardInterrupt


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return run(parser().parse_args(argv))
    except UsageError as e:
        print("whereami replay: error: %s" % e, file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\nwhereami replay: interrupted; everything it started is stopped, nothing "
              "written", file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
