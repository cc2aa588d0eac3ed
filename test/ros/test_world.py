#!/usr/bin/python3
"""rostest of the world node (see world.test). Runs on sim time; waits on conditions with
timeouts, never on sleeps. Dimensions and limits come from robot_description, the map and the
node's parameters, never written twice here."""
import math
import os
import subprocess
import sys
import tempfile
import unittest

import rospy
import rostest
import roslib.packages
import tf2_ros
import yaml
from geometry_msgs.msg import Pose2D, Twist
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import CameraInfo, Image, JointState, LaserScan
from std_srvs.srv import Empty
from whereami.msg import Contacts
from whereami.srv import Teleport

from sim_helpers import (WALL_TIMEOUT, Recorder, RobotGeometry, angle_diff, first_occupied_face,
                         pose_of, quaternion_matrix, relative, wait_sim_time)

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")
PKG = roslib.packages.get_pkg_dir("whereami")
# A straight corridor in the arena along y = -2 from x = 2.5 west to the west bay's barrier:
# over 5 m, enough to reach top speed (2 s at the default wheel acceleration) before the wall.
CORRIDOR_START = (2.5, -2.0, math.pi)
WEST = (-1.0, 0.0)


def finite_odometry(m):
    p, t = m.pose.pose, m.twist.twist
    return all(math.isfinite(v) for v in (
        p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y,
        p.orientation.z, p.orientation.w, t.linear.x, t.linear.y, t.angular.z))


class WorldTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_world")
        cls.truth = Recorder("ground_truth", Odometry)
        cls.odom = Recorder("odom", Odometry)
        cls.scan = Recorder("scan", LaserScan)
        cls.image = Recorder("camera/image_raw", Image)
        cls.info = Recorder("camera/camera_info", CameraInfo)
        cls.joints = Recorder("joint_states", JointState)
        cls.contacts = Recorder("contacts", Contacts)
        # A second world with the shipped odometry noise, driven by its own ~script.
        cls.noisy_truth = Recorder("noisy/ground_truth", Odometry)
        cls.noisy_odom = Recorder("noisy/odom", Odometry)
        cls.noisy_joints = Recorder("noisy/joint_states", JointState)
        cls.noisy_contacts = Recorder("noisy/contacts", Contacts)
        cls.cmd = rospy.Publisher("cmd_vel", Twist, queue_size=10)
        cls.tf = tf2_ros.Buffer(rospy.Duration(30.0))
        cls.tf_listener = tf2_ros.TransformListener(cls.tf)
        rospy.wait_for_service("world/teleport", timeout=WALL_TIMEOUT)
        cls.teleport = rospy.ServiceProxy("world/teleport", Teleport)
        cls.reset = rospy.ServiceProxy("world/reset_world", Empty)
        cls.geometry = RobotGeometry(
            rospy.get_param("robot_description"),
            base=rospy.get_param("world/base_frame", "base_footprint"),
            left_wheel_joint=rospy.get_param("world/left_wheel_joint", "left_wheel_joint"),
            right_wheel_joint=rospy.get_param("world/right_wheel_joint", "right_wheel_joint"))
        cls.map = rospy.wait_for_message("map", OccupancyGrid, timeout=WALL_TIMEOUT)

    # --- helpers -------------------------------------------------------------------------

    def drive(self, v, w, seconds, stop=True):
        """Publish cmd_vel at 20 Hz of sim time for `seconds`, then (unless stop=False) stop.
        Returns the sim time (as this node saw it, never ahead of the world's) of the last
        (v, w) published."""
        end = rospy.Time.now().to_sec() + seconds
        t = Twist()
        t.linear.x, t.angular.z = v, w
        while True:
            now = rospy.Time.now().to_sec()
            if now >= end:
                break
            self.cmd.publish(t)
            last = now
            wait_sim_time(now + 0.05)
        if stop:
            self.cmd.publish(Twist())
        return last

    def place(self, x, y, yaw):
        """Teleport to (x, y, yaw) and return the first ground truth there."""
        self.assertTrue(self.teleport(Pose2D(x, y, yaw)).success)

        def there(m):
            p = pose_of(m[-1])
            return math.hypot(p[0] - x, p[1] - y) < 1e-6 and abs(angle_diff(p[2], yaw)) < 1e-6
        return self.truth.wait_for(there, "the teleport to (%g, %g, %g)" % (x, y, yaw))

    def stop_and_wait_at_rest(self):
        self.cmd.publish(Twist())
        return self.truth.wait_for(
            lambda m: m[-1].twist.twist.linear.x == 0.0 and m[-1].twist.twist.angular.z == 0.0,
            "the robot at rest")

    def between(self, rec, t0, t1):
        with rec.cond:
            return [m for m in rec.msgs if t0 <= m.header.stamp.to_sec() <= t1]

    def west_wall_face(self, pose):
        """x of the face of the first wall the robot at `pose` meets driving west, from the map
        (the cells the world node extrudes) across the robot's whole width."""
        g = self.geometry
        y_lo, y_hi = -g.reach(pose, (0.0, -1.0)), g.reach(pose, (0.0, 1.0))
        return first_occupied_face(self.map, -g.reach(pose, WEST), y_lo, y_hi, -1)

    def into_the_west_wall(self, start, v, seconds):
        """From `start` (facing west) command speed v until the robot is stopped at a wall,
        push on for 1 s; returns (truth on stopping, truth after pushing, wall face x, messages of
        the run)."""
        t_start = self.place(*start).header.stamp.to_sec()
        wall = self.west_wall_face(start)
        n_before = self.contacts.latest().collisions
        end = t_start + seconds
        t = Twist()
        t.linear.x = v
        while True:
            now = rospy.Time.now().to_sec()
            self.assertLess(now, end, "the robot did not stop at the wall within %.0f s" % seconds)
            self.cmd.publish(t)
            c, truth = self.contacts.latest(), self.truth.latest()
            if c.in_contact and c.collisions > n_before and abs(truth.twist.twist.linear.x) < 1e-3:
                break
            wait_sim_time(now + 0.05)
        self.assertEqual(c.touching, "wall")
        stopped = truth
        odom_stopped = self.odom.wait_for(
            lambda m: m[-1].header.stamp >= stopped.header.stamp, "odometry at the stop")
        self.drive(v, 0.0, 1.0)  # keep pushing
        t_end = rospy.Time.now().to_sec()
        pushed = self.truth.wait_for(lambda m: m[-1].header.stamp.to_sec() >= t_end, "the push")
        odom_pushed = self.odom.wait_for(
            lambda m: m[-1].header.stamp >= pushed.header.stamp, "odometry after the push")
        # While the robot is held by the wall its wheels turn on (they slip), so odometry runs
        # ahead of ground truth, as on a real robot (docs/world.md).
        wheel_speed = min(abs(v), self.geometry.top_speed)
        self.assertGreater(math.hypot(pose_of(odom_pushed)[0] - pose_of(odom_stopped)[0],
                                      pose_of(odom_pushed)[1] - pose_of(odom_stopped)[1]),
                           0.5 * wheel_speed * 1.0, "the wheels slip against the wall")
        run = self.between(self.truth, t_start, pushed.header.stamp.to_sec())
        rospy.loginfo("into the wall at %.2f m/s: fastest %.5f m/s, stopped x %.5f, pushed x "
                      "%.5f", v, max(abs(m.twist.twist.linear.x) for m in run),
                      pose_of(stopped)[0], pose_of(pushed)[0])
        return stopped, pushed, wall, run

    def assert_front_at_wall(self, truth, wall):
        """The robot's front ends within 1 cm of the wall's face, and not beyond it. The front
        is the westmost point of all its collision geometry (what the physics collides), which
        is, on both robots today, the camera's box, 5 cm ahead of the chassis. "Not beyond"
        allows 0.2 mm for the contact solver's residual penetration (0.03 mm at top speed)."""
        front = -self.geometry.reach(pose_of(truth), WEST)
        gap = front - wall
        rospy.loginfo("front at %.5f, wall face at %.5f: gap %.3e m", front, wall, gap)
        self.assertGreaterEqual(gap, -0.0002, "front %.5f is %.5f m inside the wall at %.5f"
                                % (front, -gap, wall))
        self.assertLessEqual(gap, 0.01, "front %.4f stopped %.4f m short of the wall at %.4f"
                             % (front, gap, wall))

    def run_world_expecting_error(self, args, ns="bad_world", env=None):
        """Run the world binary with `args`; it must exit 1 with one line on stderr, returned."""
        binary = roslib.packages.find_node("whereami", "world")[0]
        p = subprocess.run([binary] + args + ["__name:=world", "__ns:=/" + ns],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           universal_newlines=True, timeout=WALL_TIMEOUT,
                           env=dict(os.environ, **(env or {})))
        self.assertEqual(p.returncode, 1, p.stderr)
        lines = p.stderr.strip().splitlines()
        self.assertEqual(len(lines), 1, p.stderr)
        self.assertTrue(lines[0].startswith("world: error: "), lines[0])
        rospy.loginfo("bad input: %s", lines[0])
        return lines[0]

    # --- tests ---------------------------------------------------------------------------

    def test_01_rates_frames_and_camera(self):
        for rec, n in ((self.scan, 30), (self.odom, 150), (self.image, 20)):
            rec.wait_for(lambda m, n=n: len(m) >= n, "%d messages" % n)
        for rec, rate in ((self.scan, 10.0), (self.odom, 50.0), (self.image, 5.0)):
            stamps = [m.header.stamp.to_sec() for m in rec.msgs[-min(len(rec.msgs), 100):]]
            gaps = sorted(b - a for a, b in zip(stamps, stamps[1:]))
            median = gaps[len(gaps) // 2]
            self.assertGreater(median, 0.0)
            self.assertGreaterEqual(1.0 / median, rate * 0.999, rec.sub.name)
        scan = self.scan.latest()
        self.assertEqual(scan.header.frame_id, "laser_link")
        self.assertEqual(len(scan.ranges), 360)
        finite = [r for r in scan.ranges if math.isfinite(r)]
        self.assertGreater(len(finite), 100, "the arena's walls are in view")
        odom = self.odom.latest()
        self.assertEqual((odom.header.frame_id, odom.child_frame_id), ("odom", "base_footprint"))
        truth = self.truth.latest()
        self.assertEqual((truth.header.frame_id, truth.child_frame_id), ("map", "base_footprint"))
        img = self.image.latest()
        self.assertEqual((img.width, img.height, img.encoding), (320, 240, "rgb8"))
        data = bytearray(img.data)
        self.assertEqual(len(data), 320 * 240 * 3)
        mean = sum(data) / float(len(data))
        var = sum((b - mean) ** 2 for b in data[::7]) / len(data[::7])
        self.assertGreater(math.sqrt(var), 10.0, "the camera image is not uniform")

    def test_02_camera_info_matches_image_and_optical_frame(self):
        info = self.info.wait_for(lambda m: len(m) > 0, "camera_info")
        self.image.wait_for(lambda m: m and m[-1].header.stamp >= info.header.stamp,
                            "an image as new as the camera_info")
        with self.image.cond:
            same = [m for m in self.image.msgs if m.header.stamp == info.header.stamp]
        self.assertEqual(len(same), 1, "one image for each camera_info, with its stamp")
        img = same[0]
        self.assertEqual(img.encoding, "rgb8")
        self.assertEqual(img.step, img.width * 3)
        self.assertEqual(len(img.data), img.step * img.height)
        self.assertEqual((info.width, info.height), (img.width, img.height))
        self.assertEqual(info.header.frame_id, img.header.frame_id)
        self.assertEqual(info.header.frame_id,
                         rospy.get_param("world/camera_frame", "camera_optical_frame"))
        k = info.K
        fx, fy, cx, cy = k[0], k[4], k[2], k[5]
        self.assertGreater(fx, 0.0)
        self.assertAlmostEqual(fx, fy, delta=1e-9 * fx, msg="square pixels")
        self.assertEqual((k[1], k[3], k[6], k[7], k[8]), (0.0, 0.0, 0.0, 0.0, 1.0), "no skew")
        self.assertLessEqual(abs(cx - img.width / 2.0), 1.0, "cx at the centre")
        self.assertLessEqual(abs(cy - img.height / 2.0), 1.0, "cy at the centre")
        hfov = rospy.get_param("world/camera/hfov")
        self.assertAlmostEqual(2 * math.atan(img.width / 2.0 / fx), hfov, delta=0.01 * hfov,
                               msg="fx gives the configured horizontal field of view")
        self.assertEqual(tuple(info.P), (fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0))
        # REP 103 optical frame: z forward along the camera link's x axis, x right (-y of the
        # camera link), y down (-z).
        optical = info.header.frame_id
        camera_link = self.geometry.parent_joint[optical].find("parent").get("link")
        rot = {}
        for frame in (optical, camera_link):
            t = self.tf.lookup_transform("base_link", frame, rospy.Time(0),
                                         rospy.Duration(WALL_TIMEOUT))
            rot[frame] = quaternion_matrix(t.transform.rotation)
        col = lambda m, i: tuple(m[r][i] for r in range(3))  # noqa: E731
        for opt_axis, cam_axis, sign in ((2, 0, 1.0), (0, 1, -1.0), (1, 2, -1.0)):
            a, b = col(rot[optical], opt_axis), col(rot[camera_link], cam_axis)
            for p, q in zip(a, b):
                self.assertAlmostEqual(p, sign * q, delta=1e-3,
                                       msg="optical axis %d = %+d * %s axis %d"
                                       % (opt_axis, sign, camera_link, cam_axis))

    def test_03_camera_sees_a_landmark_where_camera_info_says(self):
        # The red post, seen from 2 m with the robot turned 0.25 rad right of it: the image
        # must show it where camera_info's K and the optical frame's tf project it.
        world = yaml.safe_load(open(rospy.get_param("world/world")))
        post = next(s for s in world["solids"] if s["name"] == "landmark_red")
        px, py = post["at"][:2]
        radius = post["cylinder"][0]
        pose = (px + 2.0, py, math.pi - 0.25)
        truth = self.place(*pose)
        img = self.image.wait_for(lambda m: m[-1].header.stamp > truth.header.stamp,
                                  "an image after the teleport")
        info = self.info.wait_for(lambda m: m[-1].header.stamp >= img.header.stamp,
                                  "its camera_info")
        fx, fy, cx, cy = info.K[0], info.K[4], info.K[2], info.K[5]
        t = self.tf.lookup_transform("base_footprint", img.header.frame_id, rospy.Time(0),
                                     rospy.Duration(WALL_TIMEOUT)).transform
        r_cam = quaternion_matrix(t.rotation)
        c_cam = (t.translation.x, t.translation.y, t.translation.z)

        def project(x, y, z):
            """Map point -> pixel (u, v) and depth through the truth pose, the tf and K."""
            bx, by, byaw = pose_of(truth)
            dx, dy = x - bx, y - by
            pb = (math.cos(byaw) * dx + math.sin(byaw) * dy,
                  -math.sin(byaw) * dx + math.cos(byaw) * dy, z)
            d = [pb[i] - c_cam[i] for i in range(3)]
            pc = [sum(r_cam[i][k] * d[i] for i in range(3)) for k in range(3)]  # R^T d
            self.assertGreater(pc[2], 0.0, "the post is in front of the camera")
            return cx + fx * pc[0] / pc[2], cy + fy * pc[1] / pc[2], pc[2]

        def red(u, v):
            i = (int(round(v)) * img.width + int(round(u))) * 3
            r, g, b = img.data[i], img.data[i + 1], img.data[i + 2]
            return r > 80 and r > 3 * g and r > 3 * b

        u_axis, v_camera, depth = project(px, py, c_cam[2])  # the post's axis, camera height
        row = int(round(v_camera))
        cols = [u for u in range(img.width) if red(u, row)]
        self.assertTrue(cols, "the red post is in the image")
        self.assertAlmostEqual(sum(cols) / float(len(cols)), u_axis, delta=3.0,
                               msg="the post's centre column")
        width = fx * 2 * radius / depth
        self.assertAlmostEqual(len(cols), width, delta=max(3.0, 0.15 * width),
                               msg="the post's width in pixels")
        self.assertLess(u_axis, cx - 30, "turned right of the post, it appears left of centre")
        # Up is up: the post's foot on the floor projects below the centre; red above it, floor
        # below it.
        _, v_foot, _ = project(px, py, 0.0)
        self.assertGreater(v_foot, cy + 5)
        self.assertTrue(red(u_axis, v_foot - 4), "the post above its foot")
        self.assertFalse(red(u_axis, v_foot + 4), "the floor below the post's foot")

    def test_04_noise_free_odometry_follows_ground_truth(self):
        start_truth = self.place(-1.5, -1.0, 0.0)
        stamp0 = start_truth.header.stamp
        self.odom.wait_for(lambda m: m[-1].header.stamp >= stamp0, "odometry at the start")
        self.drive(0.3, 0.0, 2.0)
        self.drive(0.25, 0.5, 2.0)
        last = self.truth.latest().header.stamp
        self.odom.wait_for(lambda m: m[-1].header.stamp >= last, "odometry at the end")
        odom_by_stamp = {m.header.stamp: m for m in self.odom.msgs}
        t0 = pose_of(start_truth)
        o0 = pose_of(odom_by_stamp[stamp0])
        compared = 0
        worst = worst_yaw = 0.0
        for m in self.truth.msgs:
            if m.header.stamp <= stamp0 or m.header.stamp > last or m.header.stamp not in odom_by_stamp:
                continue
            dt = relative(t0, pose_of(m))
            do = relative(o0, pose_of(odom_by_stamp[m.header.stamp]))
            worst = max(worst, math.hypot(dt[0] - do[0], dt[1] - do[1]))
            worst_yaw = max(worst_yaw, abs(angle_diff(dt[2], do[2])))
            compared += 1
        self.assertGreater(compared, 100)
        moved = relative(t0, pose_of(self.truth.latest()))
        self.assertGreater(math.hypot(moved[0], moved[1]), 0.8, "the robot drove")
        self.assertGreater(abs(moved[2]), 0.5, "the robot turned")
        self.assertLess(worst, 0.001, "odometry without noise equals ground truth to 1 mm")
        self.assertLess(worst_yaw, 0.001, "... and its yaw to 1 mrad")

    def test_05_shipped_odometry_noise_stays_within_the_slip_model(self):
        # The node in namespace `noisy` runs config/world.yaml as shipped and drives its
        # ~script (straight ahead) from its spawn; the test only watches.
        with open(os.path.join(PKG, "config", "world.yaml")) as f:
            shipped = yaml.safe_load(f)["odom"]
        ns = "noisy/world/"
        sigma = rospy.get_param(ns + "odom/slip_stddev")
        self.assertEqual(sigma, shipped["slip_stddev"], "the shipped slip noise")
        self.assertGreater(sigma, 0.0)
        for k in ("left_radius_error", "right_radius_error", "separation_error"):
            # The bound below is for random slip alone; shipped systematic errors need another.
            self.assertEqual(rospy.get_param(ns + "odom/" + k), 0.0, k)
        script = rospy.get_param(ns + "script")
        self.assertTrue(all(w == 0.0 for _, _, w in script), "a straight drive")
        # Script, then cmd_timeout with the last command, then the wheels ramp down.
        done = sum(d for d, _, _ in script) + rospy.get_param(ns + "cmd_timeout") + 3.0
        truth = self.noisy_truth.wait_for(
            lambda m: m[-1].header.stamp.to_sec() > done, "the end of the noisy script")
        self.assertEqual((truth.twist.twist.linear.x, truth.twist.twist.angular.z), (0.0, 0.0))
        odom = self.noisy_odom.wait_for(lambda m: m[-1].header.stamp >= truth.header.stamp,
                                        "its odometry")
        odom = next(m for m in reversed(self.noisy_odom.msgs)
                    if m.header.stamp == truth.header.stamp)
        joints = self.noisy_joints.wait_for(lambda m: m[-1].header.stamp >= truth.header.stamp,
                                            "its joint states")
        self.assertEqual(self.noisy_contacts.latest().collisions, 0, "a drive in free space")
        spawn = tuple(rospy.get_param(ns + k) for k in ("x", "y", "yaw"))
        rel = relative(spawn, pose_of(truth))  # ground truth in the odom frame (odom starts at 0)
        length = rel[0]
        self.assertGreater(length, 2.0, "the script drove")
        self.assertLess(abs(rel[1]) + abs(rel[2]), 1e-6, "the true path is straight")
        o = pose_of(odom)
        err = (o[0] - rel[0], o[1] - rel[1], angle_diff(o[2], rel[2]))
        # Bound from the slip model (src/sim/diff_drive.cpp, WheelOdometry::update): each
        # encoder increment dphi gets N(0, sigma^2 |dphi|), independently per wheel and step,
        # so a wheel's accumulated error after turning Phi radians forward is N(0, sigma^2 Phi),
        # whatever the step size. With r the wheel radius, b the separation, along a straight
        # path of length L (Phi = L / r for each wheel), to first order:
        #   along track   ds = r (e_l + e_r) / 2       var = r^2 sigma^2 2 Phi / 4 = r sigma^2 L / 2
        #   heading       dth(s) = r (e_r(s) - e_l(s)) / b, a random walk in the distance s:
        #                 var dth(s) = r^2 sigma^2 (2 s / r) / b^2 = 2 r sigma^2 s / b^2;
        #                 in general var dth = r^2 sigma^2 (Phi_l + Phi_r) / b^2
        #   lateral       dy = int_0^L dth(s) ds, var = (2 r sigma^2 / b^2) int int min(s, t)
        #                 = (2 r sigma^2 / b^2) L^3 / 3
        # Each component must be within 4 standard deviations (two-sided 6e-5 each), and
        # non-zero (without noise they agree to 1e-9; the seed is fixed, so the run is
        # deterministic and this check cannot flicker).
        r, b = self.geometry.wheel_radius, self.geometry.wheel_separation
        phi_l, phi_r = joints.position
        self.assertAlmostEqual(r * (phi_l + phi_r) / 2, length, delta=1e-3,
                               msg="the wheels rolled the path")
        sd_along = math.sqrt(r * sigma ** 2 * length / 2)
        sd_yaw = r * sigma * math.sqrt(abs(phi_l) + abs(phi_r)) / b
        sd_lateral = math.sqrt(2 * r * sigma ** 2 / b ** 2 * length ** 3 / 3)
        rospy.loginfo("noisy drive of %.3f m: error along %.4f (sd %.4f) m, lateral %.4f "
                      "(sd %.4f) m, yaw %.4f (sd %.4f) rad", length, err[0], sd_along, err[1],
                      sd_lateral, err[2], sd_yaw)
        self.assertLessEqual(abs(err[0]), 4 * sd_along, "along-track error")
        self.assertLessEqual(abs(err[1]), 4 * sd_lateral, "lateral error")
        self.assertLessEqual(abs(err[2]), 4 * sd_yaw, "yaw error")
        # The odometry's published covariance says the same (the drive runs along odom's x).
        c = odom.pose.covariance
        for published, sd, what in ((c[0], sd_along, "x"), (c[7], sd_lateral, "y"),
                                    (c[35], sd_yaw, "yaw")):
            self.assertAlmostEqual(math.sqrt(published), sd, delta=0.15 * sd,
                                   msg="published %s stddev" % what)
        self.assertGreater(math.hypot(err[0], err[1]), 1e-4, "the noise moved the odometry")
        self.assertGreater(abs(err[2]), 1e-5, "the noise turned the odometry")

    def test_06_a_wall_stops_the_robot(self):
        # The west bay's barrier, driven into slowly; its face comes from the map.
        stopped, pushed, wall, _ = self.into_the_west_wall((-2.2, -2.0, math.pi), 0.4, 6.0)
        self.assertLess(wall, -2.5, "the wall of the west bay")
        self.assert_front_at_wall(stopped, wall)
        self.assert_front_at_wall(pushed, wall)
        self.assertAlmostEqual(pose_of(pushed)[0], pose_of(stopped)[0], delta=0.001,
                               msg="pushing on does not move it")

    def test_07_a_wall_stops_the_robot_at_top_speed(self):
        top = self.geometry.top_speed  # the URDF's wheel speed limit times the wheel radius
        stopped, pushed, wall, run = self.into_the_west_wall(CORRIDOR_START, top, 10.0)
        fastest = max(abs(m.twist.twist.linear.x) for m in run)
        self.assertGreaterEqual(fastest, 0.99 * top, "reached top speed before the wall")
        self.assertLessEqual(fastest, 1.01 * top)
        self.assert_front_at_wall(stopped, wall)
        self.assert_front_at_wall(pushed, wall)
        self.assertAlmostEqual(pose_of(pushed)[0], pose_of(stopped)[0], delta=0.001,
                               msg="pushing on does not move it")
        self.assertLess(max(abs(pose_of(m)[1] - CORRIDOR_START[1]) for m in run), 0.01,
                        "straight into the wall")

    def test_08_speed_above_the_wheel_limit_is_clamped(self):
        g = self.geometry
        # Straight: 50 times the top speed, along the corridor into the wall.
        stopped, pushed, wall, run = self.into_the_west_wall(CORRIDOR_START, 50 * g.top_speed,
                                                             10.0)
        fastest = max(abs(m.twist.twist.linear.x) for m in run)
        self.assertLessEqual(fastest, 1.01 * g.top_speed, "clamped to the wheel limit")
        self.assertGreaterEqual(fastest, 0.99 * g.top_speed, "clamped, not stopped")
        self.assert_front_at_wall(stopped, wall)
        # On the spot: a spin rate 50 times what the wheels allow.
        t0 = self.place(-1.5, -1.0, 0.0).header.stamp.to_sec()
        self.drive(0.0, 50 * g.top_spin_rate, 3.0)
        t1 = rospy.Time.now().to_sec()
        self.stop_and_wait_at_rest()
        run = self.between(self.truth, t0, t1)
        fastest = max(abs(m.twist.twist.angular.z) for m in run)
        self.assertLessEqual(fastest, 1.01 * g.top_spin_rate, "clamped spin")
        self.assertGreaterEqual(fastest, 0.99 * g.top_spin_rate, "clamped, not stopped")
        self.assertLess(max(math.hypot(pose_of(m)[0] + 1.5, pose_of(m)[1] + 1.0) for m in run),
                        1e-6, "on the spot")
        wheel = max(abs(v) for m in self.between(self.joints, t0, t1) for v in m.velocity)
        self.assertLessEqual(wheel, g.max_wheel_speed * (1 + 1e-9), "wheels within the limit")

    def test_09_non_finite_cmd_vel_is_ignored(self):
        # The node drops a non-finite cmd_vel (docs/world.md): the previous command stays, and
        # since a dropped message is no command, the cmd_timeout then stops the wheels although
        # non-finite messages keep coming.
        timeout = rospy.get_param("world/cmd_timeout")
        self.assertGreater(timeout, 0.2)
        t_begin = self.place(-1.5, -1.0, 0.0).header.stamp.to_sec()
        t_valid = self.drive(0.3, 0.0, 1.0, stop=False)  # reaches 0.3 m/s within 0.3 s
        nan, inf = float("nan"), float("inf")
        bad = [(nan, 0.0), (inf, 0.0), (0.3, nan), (-inf, inf), (nan, nan), (0.0, -inf)]
        i, t_stop = 0, None
        while True:
            now = rospy.Time.now().to_sec()
            if t_stop is not None and now >= t_stop + 1.0:
                break  # non-finite commands for 1 s of sim time after the stop
            self.assertLess(now, t_valid + timeout + 5.0, "the robot did not stop")
            t = Twist()
            t.linear.x, t.angular.z = bad[i % len(bad)]
            self.cmd.publish(t)
            i += 1
            last = self.truth.latest()
            if t_stop is None and last.twist.twist.linear.x == 0.0:
                t_stop = last.header.stamp.to_sec()
            wait_sim_time(now + 0.05)
        t_end = rospy.Time.now().to_sec()
        self.truth.wait_for(lambda m: m[-1].header.stamp.to_sec() >= t_end, "truth to the end")
        self.odom.wait_for(lambda m: m[-1].header.stamp.to_sec() >= t_end, "odom to the end")
        for rec in (self.truth, self.odom):
            msgs = self.between(rec, t_begin, t_end)
            self.assertGreater(len(msgs), 100)
            self.assertTrue(all(finite_odometry(m) for m in msgs), "all finite on " + rec.sub.name)
        # The world received the last finite command at its sim time >= t_valid, so the
        # wheels keep 0.3 m/s until t_valid + timeout at least.
        kept = [m.twist.twist.linear.x for m in self.between(self.truth, t_valid + 0.05,
                                                             t_valid + timeout - 0.05)]
        self.assertGreater(len(kept), 5)
        for v in kept:
            self.assertAlmostEqual(v, 0.3, delta=1e-3, msg="the previous command stays")
        for m in self.between(self.truth, t_stop, t_end):
            self.assertEqual((m.twist.twist.linear.x, m.twist.twist.angular.z), (0.0, 0.0),
                             "stopped, and stays stopped under non-finite commands")

    def test_10_teleport_moves_ground_truth_not_odometry(self):
        # The wheels must be at rest first, or odometry still moves while they spin down.
        self.cmd.publish(Twist())
        at_rest = self.odom.wait_for(
            lambda m: m[-1].twist.twist.linear.x == 0.0 and m[-1].twist.twist.angular.z == 0.0,
            "the wheels at rest")
        odom_before = pose_of(at_rest)
        self.assertTrue(self.teleport(Pose2D(1.5, 3.5, 0.5)).success)
        truth = self.truth.wait_for(
            lambda m: math.hypot(pose_of(m[-1])[0] - 1.5, pose_of(m[-1])[1] - 3.5) < 1e-6,
            "ground truth at the teleport target")
        odom_after = pose_of(self.odom.wait_for(
            lambda m: m[-1].header.stamp >= truth.header.stamp, "odometry after the teleport"))
        self.assertAlmostEqual(odom_after[0], odom_before[0], delta=0.01)
        self.assertAlmostEqual(odom_after[1], odom_before[1], delta=0.01)
        bad = self.teleport(Pose2D(float("nan"), 0.0, 0.0))
        self.assertFalse(bad.success)
        # Into a wall: refused with the reason, and the robot stays where it was.
        face = self.west_wall_face((1.5, 3.5, math.pi))
        inside = self.teleport(Pose2D(face - 0.05, 3.5, 0.0))
        self.assertFalse(inside.success)
        self.assertIn("wall", inside.message)
        self.assertLess(math.hypot(pose_of(self.truth.latest())[0] - 1.5,
                                   pose_of(self.truth.latest())[1] - 3.5), 1e-6)

    def test_11_reset_returns_to_spawn(self):
        # The reset publishes one contacts message of its own; it may arrive after the
        # ground truth and odometry that follow it, so wait for it rather than take the latest.
        with self.contacts.cond:
            n_before = len(self.contacts.msgs)
        self.reset()
        self.truth.wait_for(lambda m: math.hypot(pose_of(m[-1])[0] + 1.5,
                                                 pose_of(m[-1])[1] + 1.0) < 1e-6, "the spawn")
        o = self.odom.wait_for(lambda m: math.hypot(*pose_of(m[-1])[:2]) < 1e-6, "odom at zero")
        self.assertAlmostEqual(pose_of(o)[2], 0.0, places=6)
        self.contacts.wait_for(lambda m: len(m) > n_before, "the reset's contacts message")
        self.assertEqual(self.contacts.msgs[n_before].collisions, 0,
                         "the reset clears the collision count")

    def test_12_bad_world_exits_with_one_line(self):
        missing = os.path.join(tempfile.mkdtemp(), "nope.yaml")
        line = self.run_world_expecting_error(["_world:=" + missing])
        self.assertIn(missing, line)
        self.assertIn("cannot open", line)

    def test_13_broken_urdf_exits_with_one_line(self):
        with open(os.path.join(DATA, "broken.urdf")) as f:
            rospy.set_param("/bad_urdf/robot_description", f.read())
        line = self.run_world_expecting_error(["_world:=" + rospy.get_param("world/world")],
                                              ns="bad_urdf")
        self.assertIn("robot_description", line)
        self.assertIn("URDF does not parse", line)

    def test_14_broken_map_exits_with_one_line(self):
        # A world file whose map is missing: the line names the map file it looked for.
        line = self.run_world_expecting_error(
            ["_world:=" + os.path.join(DATA, "world_missing_map.yaml")])
        self.assertIn(os.path.join(DATA, "no_such_map.yaml"), line)
        self.assertIn("cannot open", line)
        # A map_server YAML without its resolution, given as the world.
        broken = os.path.join(DATA, "map_no_resolution.yaml")
        line = self.run_world_expecting_error(["_world:=" + broken])
        self.assertIn(broken, line)
        self.assertIn("'resolution'", line)

    def test_15_bad_time_scale_exits_with_one_line(self):
        line = self.run_world_expecting_error(["_world:=" + rospy.get_param("world/world")],
                                              env={"WHEREAMI_TIME_SCALE": "3"})
        self.assertIn("WHEREAMI_TIME_SCALE='3'", line)
        self.assertIn("(0, 1]", line)


if __name__ == "__main__":
    rostest.rosrun("whereami", "test_world", WorldTest, sys.argv)
