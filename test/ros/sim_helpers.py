"""Helpers shared by the rostests that drive the world node: recording topics, waiting on
conditions in sim time (never on sleeps), planar poses, and a waypoint driver that steers by
ground truth (the tests may look at the truth; the localiser under test never does)."""
import math
import threading
import time

import rospy
from geometry_msgs.msg import Twist
# Poses: the project's one definition, re-exported for the tests.
from whereami_tools.metrics import angle_diff, pose_of, relative, yaw_of  # noqa: F401
from whereami_tools.pace import wall

WALL_TIMEOUT = wall(60.0)  # s of wall time for any one condition (more in a slowed build)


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


# --- Robot geometry from the URDF (robot_description), for tests that need the robot's extent
# or its limits without writing a dimension twice. Pure Python (no numpy); 3x3 matrices are
# tuples of rows.
import xml.etree.ElementTree as _ET


def _matmul(a, b):
    return tuple(tuple(sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3))
                 for i in range(3))


def _matvec(a, v):
    return tuple(sum(a[i][k] * v[k] for k in range(3)) for i in range(3))


def _dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def rpy_matrix(roll, pitch, yaw):
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) * Ry(pitch) * Rx(roll)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rz = ((cy, -sy, 0.0), (sy, cy, 0.0), (0.0, 0.0, 1.0))
    ry = ((cp, 0.0, sp), (0.0, 1.0, 0.0), (-sp, 0.0, cp))
    rx = ((1.0, 0.0, 0.0), (0.0, cr, -sr), (0.0, sr, cr))
    return _matmul(rz, _matmul(ry, rx))


def quaternion_matrix(q):
    """Rotation matrix of a geometry_msgs Quaternion."""
    x, y, z, w = q.x, q.y, q.z, q.w
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
            (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
            (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)))


def _origin(elem):
    """(R, t) of an <origin> child of `elem` (identity when absent)."""
    o = elem.find("origin") if elem is not None else None
    xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
    rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
    return rpy_matrix(*rpy), tuple(xyz)


def _compose(a, b):
    """(R, t) of a * b."""
    ra, ta = a
    rb, tb = b
    return _matmul(ra, rb), tuple(x + y for x, y in zip(_matvec(ra, tb), ta))


class RobotGeometry:
    """Collision geometry and wheel limits of a URDF, expressed in its base frame (the world
    node's `base_frame`, base_footprint by default)."""

    def __init__(self, urdf_xml, base="base_footprint", left_wheel_joint="left_wheel_joint",
                 right_wheel_joint="right_wheel_joint"):
        root = _ET.fromstring(urdf_xml)
        self.links = {l.get("name"): l for l in root.findall("link")}
        self.joints = {j.get("name"): j for j in root.findall("joint")}
        self.parent_joint = {j.find("child").get("link"): j for j in root.findall("joint")}
        self.base = base
        # Every collision part: (type, R, centre, dims) in the base frame; dims are the box's
        # half sizes, (radius, half length) of a cylinder, (radius,) of a sphere.
        self.parts = []
        for name, link in self.links.items():
            pose = self.link_in_base(name)
            if pose is None:
                continue
            for col in link.findall("collision"):
                r, t = _compose(pose, _origin(col))
                g = col.find("geometry")
                if g.find("box") is not None:
                    size = [float(v) for v in g.find("box").get("size").split()]
                    self.parts.append(("box", r, t, tuple(s / 2 for s in size), name))
                elif g.find("cylinder") is not None:
                    c = g.find("cylinder")
                    self.parts.append(("cylinder", r, t, (float(c.get("radius")),
                                                          float(c.get("length")) / 2), name))
                elif g.find("sphere") is not None:
                    self.parts.append(("sphere", r, t, (float(g.find("sphere").get("radius")),),
                                       name))
                else:
                    raise ValueError("link %s: unsupported collision geometry" % name)
        # Wheels: radius from the child link's cylinder collision, speed limit from <limit>.
        self.wheel_radius, speeds, wheel_y = [], [], []
        for jn in (left_wheel_joint, right_wheel_joint):
            j = self.joints[jn]
            child = j.find("child").get("link")
            self.wheel_radius.append(
                float(self.links[child].find("collision/geometry/cylinder").get("radius")))
            speeds.append(float(j.find("limit").get("velocity")))
            wheel_y.append(self.link_in_base(child)[1][1])
        assert abs(self.wheel_radius[0] - self.wheel_radius[1]) < 1e-9
        self.wheel_radius = self.wheel_radius[0]
        self.max_wheel_speed = min(speeds)  # rad/s
        self.wheel_separation = abs(wheel_y[0] - wheel_y[1])
        self.top_speed = self.wheel_radius * self.max_wheel_speed  # m/s, straight ahead
        # Turning on the spot: both wheels at the limit, opposite directions.
        self.top_spin_rate = 2.0 * self.top_speed / self.wheel_separation  # rad/s

    def link_in_base(self, link):
        """(R, t) of `link` in the base frame, or None when the base is not an ancestor."""
        pose = (rpy_matrix(0, 0, 0), (0.0, 0.0, 0.0))
        while link != self.base:
            j = self.parent_joint.get(link)
            if j is None:
                return None
            pose = _compose(_origin(j), pose)
            link = j.find("parent").get("link")
        return pose

    def support(self, d):
        """max over the robot's collision geometry of p . d (base frame, d a 3-vector): how
        far the robot reaches along d. Exact for boxes, cylinders and spheres."""
        best = -float("inf")
        norm = math.sqrt(_dot(d, d))
        for kind, r, c, dims, _ in self.parts:
            axes = [tuple(r[i][k] for i in range(3)) for k in range(3)]  # columns of r
            s = _dot(c, d)
            if kind == "box":
                s += sum(h * abs(_dot(a, d)) for h, a in zip(dims, axes))
            elif kind == "cylinder":
                ad = _dot(axes[2], d)
                s += dims[1] * abs(ad) + dims[0] * math.sqrt(max(0.0, norm * norm - ad * ad))
            else:
                s += dims[0] * norm
            best = max(best, s)
        return best

    def reach(self, pose, direction):
        """How far the robot at planar `pose` (x, y, yaw) extends along the map-frame unit
        vector `direction` (dx, dy): max over its collision geometry of p_map . direction."""
        x, y, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = direction
        d_base = (c * dx + s * dy, -s * dx + c * dy, 0.0)  # R(yaw)^T * direction
        return x * dx + y * dy + self.support(d_base)


def first_occupied_face(grid, x_start, y_lo, y_hi, step_x, occupied=65):
    """Walking from x_start along x (step_x = -1: west, +1: east) through the rows of the
    OccupancyGrid `grid` covering [y_lo, y_hi], the x of the face of the first occupied cell
    (value >= `occupied`, as the world node extrudes them) that the band meets."""
    info = grid.info
    q = info.origin.orientation
    assert abs(yaw_of(q)) < 1e-9, "an axis-aligned map"
    res, ox, oy = info.resolution, info.origin.position.x, info.origin.position.y
    i0 = int(math.floor((x_start - ox) / res))
    j_lo = int(math.floor((y_lo - oy) / res))
    j_hi = int(math.floor((y_hi - oy) / res))
    faces = []
    for j in range(max(j_lo, 0), min(j_hi, info.height - 1) + 1):
        i = i0
        while 0 <= i < info.width and grid.data[j * info.width + i] < occupied:
            i += step_x
        if 0 <= i < info.width:
            faces.append(ox + (i + 1) * res if step_x < 0 else ox + i * res)
    assert faces, "no occupied cell in the band"
    return max(faces) if step_x < 0 else min(faces)
