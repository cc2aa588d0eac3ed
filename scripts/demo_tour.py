#!/usr/bin/python3
"""Drive a robot around a tour of waypoints and report how its odometry drifted and how
well the localiser (map -> base_footprint on tf) followed it, and the EKF beside it
(ekf_pose) when one runs.

    rosrun whereami demo_tour.py --out DIR/benchmark.csv [--speed 0.3] [--timeout 120]

A simple pursuit controller steers on ground truth (so the tour does not depend on the
localiser under test) through the arena's open middle; the node records ground truth,
odometry, the localiser's estimate and contacts, writes the trajectory as CSV and prints one
summary line. Exits 1 if the tour cannot be finished.
"""
import argparse
import csv
import math
import sys
import threading

import rospy
import tf2_ros
from geometry_msgs.msg import PoseWithCovarianceStamped, Twist
from nav_msgs.msg import Odometry
from whereami.msg import Contacts

TOUR = [(-1.8, 0.0), (-1.8, -1.0), (1.5, -1.0), (1.5, 0.5), (0.0, 0.0)]


def yaw_of(q):
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def pose_of(msg):
    p = msg.pose.pose
    return p.position.x, p.position.y, yaw_of(p.orientation)


class Tour:
    def __init__(self):
        self.lock = threading.Lock()
        self.truth = self.odom = None
        self.rows = []
        self.ekf = {}  # stamp -> (x, y, yaw) of ekf_pose
        self.collisions = 0
        rospy.Subscriber("ground_truth", Odometry, self.on_truth, queue_size=100)
        rospy.Subscriber("odom", Odometry, self.on_odom, queue_size=100)
        rospy.Subscriber("contacts", Contacts, self.on_contacts, queue_size=10)
        rospy.Subscriber("ekf_pose", PoseWithCovarianceStamped, self.on_ekf, queue_size=100)
        self.cmd = rospy.Publisher("cmd_vel", Twist, queue_size=1)

    def on_truth(self, m):
        with self.lock:
            self.truth = m
            if self.odom is not None:
                t, o = pose_of(m), pose_of(self.odom)
                self.rows.append((m.header.stamp.to_sec(),) + t + o)

    def on_odom(self, m):
        with self.lock:
            self.odom = m

    def on_ekf(self, m):
        with self.lock:
            self.ekf[m.header.stamp.to_sec()] = pose_of(m)

    def on_contacts(self, m):
        self.collisions = m.collisions


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--speed", type=float, default=0.3)
    ap.add_argument("--timeout", type=float, default=180.0, help="simulated seconds")
    args = ap.parse_args(rospy.myargv()[1:])
    rospy.init_node("demo_tour")
    robot = rospy.get_param("robot_description", "")
    name = robot.split('name="', 2)[1].split('"')[0] if 'name="' in robot else "robot"
    tour = Tour()
    buffer = tf2_ros.Buffer(rospy.Duration(30.0))
    tf2_ros.TransformListener(buffer)
    estimates = {}  # truth stamp -> (x, y, yaw) of the localiser's map -> base_footprint
    rospy.wait_for_message("ground_truth", Odometry, timeout=60)
    start = rospy.Time.now().to_sec()
    rate = rospy.Rate(20)
    target = 0
    while target < len(TOUR) and not rospy.is_shutdown():
        if rospy.Time.now().to_sec() - start > args.timeout:
            print("demo_tour: error: %s did not finish the tour in %.0f s" % (name, args.timeout),
                  file=sys.stderr)
            return 1
        with tour.lock:
            x, y, yaw = pose_of(tour.truth)
            stamp = tour.truth.header.stamp
        try:
            e = buffer.lookup_transform("map", "base_footprint", stamp, rospy.Duration(0.1))
            estimates[stamp.to_sec()] = (e.transform.translation.x, e.transform.translation.y,
                                         yaw_of(e.transform.rotation))
        except (tf2_ros.LookupException, tf2_ros.ExtrapolationException,
                tf2_ros.ConnectivityException):
            pass
        gx, gy = TOUR[target]
        dist = math.hypot(gx - x, gy - y)
        if dist < 0.15:
            target += 1
            continue
        err = math.atan2(gy - y, gx - x) - yaw
        err = math.atan2(math.sin(err), math.cos(err))
        t = Twist()
        t.angular.z = max(-1.5, min(1.5, 2.0 * err))
        t.linear.x = args.speed * max(0.0, math.cos(err)) ** 4 * min(1.0, dist / 0.4 + 0.3)
        tour.cmd.publish(t)
        rate.sleep()
    tour.cmd.publish(Twist())
    with tour.lock:
        rows = list(tour.rows)
        ekf = dict(tour.ekf)
    with open(args.out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", "truth_x", "truth_y", "truth_yaw", "odom_x", "odom_y", "odom_yaw",
                    "est_x", "est_y", "est_yaw", "ekf_x", "ekf_y", "ekf_yaw"])
        for r in rows:
            w.writerow(r + estimates.get(r[0], ("", "", "")) + ekf.get(r[0], ("", "", "")))
    errors = [math.hypot(e[0] - r[1], e[1] - r[2]) for r in rows
              for e in [estimates.get(r[0])] if e is not None]
    ekf_errors = [math.hypot(e[0] - r[1], e[1] - r[2]) for r in rows
                  for e in [ekf.get(r[0])] if e is not None]
    t0, tl = rows[0], rows[-1]
    length = sum(math.hypot(b[1] - a[1], b[2] - a[2]) for a, b in zip(rows, rows[1:]))

    def rel(r):  # pose relative to the start, truth and odometry each in their own frame
        out = []
        for k in (1, 4):
            dx, dy = r[k] - t0[k], r[k + 1] - t0[k + 1]
            c, s = math.cos(t0[k + 2]), math.sin(t0[k + 2])
            out.append((c * dx + s * dy, -s * dx + c * dy))
        return out
    (tx, ty), (ox, oy) = rel(tl)
    localised = ("localiser error RMSE %.3f m, final %.3f m" %
                 (math.sqrt(sum(e * e for e in errors) / len(errors)), errors[-1])
                 if errors else "no localiser on tf")
    if ekf_errors:
        localised += ", EKF beside it RMSE %.3f m" % math.sqrt(
            sum(e * e for e in ekf_errors) / len(ekf_errors))
    print("demo_tour: %-11s tour of %.1f m in %.1f s sim: odometry drift %.3f m, %s, "
          "%d collision(s); wrote %s" % (name, length, tl[0] - t0[0], math.hypot(tx - ox, ty - oy),
                                         localised, tour.collisions, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
