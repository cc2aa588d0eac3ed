"""`scripts/replay.py` (scripts/whereami replay) end to end on the real ACES bag
(../shared/data/real, README.md there): both localisers tracking from the first reference
pose; the MCL's global start on a copy of the bag's first 300 s with REP 105 frame names, a
recorded map -> odom and a TUM reference; bad input refused with exit 2 and nothing written.
Needs the workspace built and sourced (the localiser nodes are found as rosrun finds them);
the source tree's whereami_tools is put first on PYTHONPATH, so it is the one tested."""
import csv
import math
import os
import shutil
import subprocess
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
DATA = os.path.join(ROOT, "..", "shared", "data", "real")
BAG = os.path.join(DATA, "aces.bag")
MAP = os.path.join(DATA, "aces.yaml")
WALL_LIMIT = 150  # s for one run of the CLI
SCANS = 440       # the bag's README
# Bars, from the runs of 2026-12-21 (docs/replay.md): MCL 0.065 m RMSE, 100 % within 0.25 m
# tracking; a global start fixes on the 1st to 7th scan (the bag has one every ~3 s): 0.0-17.3 s
# over seeds 1-8, 14.7 s with the seed used here.
MCL_MAX_RMSE = 0.3
MCL_MIN_WITHIN = 0.9
GLOBAL_MAX_FIX_S = 20.0
SHORT_END_S = 300.0  # bag time where the copied bag ends ...
SHORT_SCANS = 88     # ... and the scans it has


def replay(out, *args):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [os.path.join(ROOT, "src")] + [p for p in os.environ.get("PYTHONPATH", "").split(
            os.pathsep) if p]), PATH="/usr/bin:/bin:" + os.environ.get("PATH", ""))
    cmd = ["/usr/bin/python3", os.path.join(ROOT, "scripts", "replay.py"), "--out", out]
    p = subprocess.run(cmd + list(args), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       text=True, timeout=WALL_LIMIT, env=env)
    return p.returncode, p.stdout, p.stderr


def read_rows(out):
    with open(os.path.join(out, "replay.csv"), newline="") as f:
        return {r["localiser"]: r for r in csv.DictReader(f)}


def number(row, column):
    return float(row[column]) if row[column] != "" else None


def copy_bag(src, dst, keep, transform=lambda topic, msg: (topic, msg), end=None):
    """The messages of `keep` topics of src, changed by `transform`, into dst."""
    import rosbag
    with rosbag.Bag(src) as bag_in, rosbag.Bag(dst, "w") as bag_out:
        for topic, msg, t in bag_in.read_messages(topics=keep):
            if end is not None and t.to_sec() > end:
                break
            topic, msg = transform(topic, msg)
            bag_out.write(topic, msg, t)


def rep105(topic, msg):
    """ACES with REP 105 names: /base_scan in laser_link, odom -> base_footprint, static
    base_footprint -> base_link -> laser_link, and a recorded map -> odom."""
    names = {"base_link": "base_footprint", "laser": "laser_link"}
    if topic == "/scan":
        msg.header.frame_id = "laser_link"
        return "/base_scan", msg
    if topic == "/tf_static":
        from geometry_msgs.msg import TransformStamped
        tr = msg.transforms[0]
        mount = TransformStamped()
        mount.header.stamp = tr.header.stamp
        mount.header.frame_id, mount.child_frame_id = "base_link", "laser_link"
        mount.transform.rotation.w = 1.0
        tr.header.frame_id, tr.child_frame_id = "base_footprint", "base_link"
        msg.transforms = [tr, mount]
        return topic, msg
    if topic == "/tf":
        from geometry_msgs.msg import TransformStamped
        for tr in msg.transforms:
            tr.child_frame_id = names.get(tr.child_frame_id, tr.child_frame_id)
        stale = TransformStamped()
        stale.header.stamp = msg.transforms[0].header.stamp
        stale.header.frame_id, stale.child_frame_id = "map", "odom"
        stale.transform.translation.x = 3.0  # a wrong localisation, never to be played
        stale.transform.rotation.w = 1.0
        msg.transforms.append(stale)
    return topic, msg


def write_tum(bag_path, tum_path):
    import rosbag
    with rosbag.Bag(bag_path) as bag, open(tum_path, "w") as f:
        f.write("# t x y z qx qy qz qw: the ACES ground truth\n")
        for _, msg, _ in bag.read_messages(topics=["/ground_truth"]):
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            f.write("%.9f %.6f %.6f 0 %.9f %.9f %.9f %.9f\n" % (
                msg.header.stamp.to_sec(), p.x, p.y, q.x, q.y, q.z, q.w))


@unittest.skipUnless(os.path.isfile(BAG), "the real bag %s is absent (the shared data set is "
                     "not on this machine): replay's end-to-end test skipped" % BAG)
class ReplayCli(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="test_replay_cli_")
        cls.both = os.path.join(cls.tmp, "both")
        cls.rc, cls.out, cls.err = replay(cls.both, "--bag", BAG, "--map", MAP,
                                          "--localiser", "both")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_both_localisers_are_scored_on_every_scan(self):
        self.assertEqual(self.rc, 0, self.out + self.err)
        rows = read_rows(self.both)
        self.assertEqual(sorted(rows), ["ekf", "mcl"])
        mcl, ekf = rows["mcl"], rows["ekf"]
        for row in (mcl, ekf):
            self.assertEqual(int(row["estimates"]), SCANS, row)
            self.assertEqual(int(row["unanswered_scans"]), 0, row)
            self.assertGreater(number(row, "cpu_s"), 0.0, row)
            self.assertTrue(0.0 <= number(row, "within_25cm") <= 1.0, row)
            self.assertLessEqual(number(row, "mean_pos_m"), number(row, "rmse_pos_m"))
            self.assertLessEqual(number(row, "rmse_pos_m"), number(row, "max_pos_err_m"))
            self.assertTrue(math.isfinite(number(row, "rmse_yaw_rad")), row)
        self.assertLess(number(mcl, "rmse_pos_m"), MCL_MAX_RMSE, mcl)
        self.assertGreater(number(mcl, "within_25cm"), MCL_MIN_WITHIN, mcl)
        self.assertEqual(number(mcl, "first_fix_s"), 0.0, mcl)

    def test_the_report_says_what_was_played(self):
        self.assertEqual(self.rc, 0, self.out + self.err)
        with open(os.path.join(self.both, "replay.md")) as f:
            text = f.read()
        for expected in ("aces.bag", "`/scan`", "`laser`", "`base_link`", "`odom`",
                         "/ground_truth", "| mcl |", "| ekf |", "440 played", "440 scored"):
            self.assertIn(expected, text)
        with open(os.path.join(self.both, "trajectory.png"), "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
        self.assertIn("replay:  50 %", self.out)

    def test_other_frame_names_a_recorded_map_to_odom_a_tum_reference_and_a_global_start(self):
        bag = os.path.join(self.tmp, "rep105.bag")
        tum = os.path.join(self.tmp, "aces.tum")
        copy_bag(BAG, bag, ["/scan", "/tf", "/tf_static"], rep105, end=SHORT_END_S)
        write_tum(BAG, tum)
        out = os.path.join(self.tmp, "rep105")
        rc, text, err = replay(out, "--bag", bag, "--map", MAP, "--localiser", "both",
                               "--reference", tum, "--global")
        self.assertEqual(rc, 0, text + err)
        rows = read_rows(out)
        self.assertEqual(sorted(rows), ["mcl"])
        row = rows["mcl"]
        self.assertEqual(row["start"], "global")
        self.assertEqual(int(row["estimates"]), SHORT_SCANS, row)
        fix = number(row, "first_fix_s")
        self.assertIsNotNone(fix, row)
        self.assertLess(fix, GLOBAL_MAX_FIX_S, row)
        self.assertGreater(number(row, "within_25cm"), MCL_MIN_WITHIN, row)
        with open(os.path.join(out, "replay.md")) as f:
            md = f.read()
        for expected in ("`/base_scan`", "`laser_link`", "base `base_footprint`",
                         "map -> odom", "(TUM)", "EKF cannot localise globally"):
            self.assertIn(expected, md)

    def test_bad_input_exits_2_with_one_line_and_writes_nothing(self):
        no_scan = os.path.join(self.tmp, "no_scan.bag")
        no_tf = os.path.join(self.tmp, "no_tf.bag")
        late = os.path.join(self.tmp, "late.tum")
        copy_bag(BAG, no_scan, ["/tf", "/tf_static", "/ground_truth"], end=60.0)
        copy_bag(BAG, no_tf, ["/scan", "/tf_static", "/ground_truth"], end=60.0)
        with open(late, "w") as f:
            f.write("5000 0 0 0 0 0 0 1\n5001 1 0 0 0 0 0 1\n")
        cases = [
            (["--bag", os.path.join(self.tmp, "absent.bag"), "--map", MAP], "no such file"),
            (["--bag", BAG, "--map", os.path.join(self.tmp, "absent.yaml")], "no such file"),
            (["--bag", no_scan, "--map", MAP], "sensor_msgs/LaserScan"),
            (["--bag", no_tf, "--map", MAP], "/tf"),
            (["--bag", BAG, "--map", MAP, "--reference", "/odom"], "not a topic"),
            (["--bag", BAG, "--map", MAP, "--reference", late], "no overlap"),
            (["--bag", BAG, "--map", MAP, "--localiser", "ekf", "--global"],
             "cannot localise globally"),
        ]
        for args, message in cases:
            out = os.path.join(self.tmp, "refused")
            if "--localiser" not in args:
                args = args + ["--localiser", "mcl"]
            rc, text, err = replay(out, *args)
            self.assertEqual(rc, 2, "%s: %s%s" % (args, text, err))
            self.assertIn(message, err, args)
            self.assertEqual(len(err.strip().splitlines()), 1, err)
            self.assertTrue(err.startswith("whereami replay: error: "), err)
            self.assertFalse(os.path.exists(out), args)


if __name__ == "__main__":
    unittest.main()
