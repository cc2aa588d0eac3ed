"""whereami_tools.replay without ROS: the TUM reader and its bad lines, the association of
estimates with the reference (interpolation, nearest within a tolerance), estimates carried by
the odometry between updates, the metrics row and its CSV, the planar tf timeline, the frames
and topics found in a bag's description, and bad input refused before anything is written."""
import contextlib
import io
import math
import os
import tempfile
import unittest

from whereami_tools import metrics, replay
from whereami_tools.experiment import UsageError

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
ARENA_MAP = os.path.join(ROOT, "maps", "arena.yaml")


def close(test, a, b, places=6):
    """Planar poses equal, yaw compared on the circle (pi and -pi are one heading)."""
    test.assertEqual(len(a), len(b))
    test.assertAlmostEqual(a[0], b[0], places=places)
    test.assertAlmostEqual(a[1], b[1], places=places)
    if len(a) > 2:
        test.assertAlmostEqual(metrics.angle_diff(a[2], b[2]), 0.0, places=places)


def tum_file(d, text, name="ref.tum"):
    path = os.path.join(d, name)
    with open(path, "w") as f:
        f.write(text)
    return path


def description(tf, scans=None, topics=None):
    """A fake describe_bag() result: `tf` {(parent, child): (static, moving)}."""
    scans = {"/scan": {"laser": 10}} if scans is None else scans
    all_topics = {t: {"type": replay.SCAN_TYPE, "count": 10} for t in scans}
    all_topics.update(topics or {})
    if any(not static for static, _ in tf.values()):
        all_topics["/tf"] = {"type": "tf2_msgs/TFMessage", "count": 100}
    return {"path": "fake.bag", "topics": all_topics,
            "scans": {t: {"frames": frames} for t, frames in scans.items()},
            "tf": {k: {"static": s, "moving": m, "count": 5} for k, (s, m) in tf.items()}}


ACES_TF = {("odom", "base_link"): (False, True), ("base_link", "laser"): (True, False)}
REP105_TF = {("odom", "base_footprint"): (False, True),
             ("base_footprint", "base_link"): (True, False),
             ("base_link", "laser_link"): (True, False),
             ("base_link", "camera_link"): (True, False),
             ("base_link", "left_wheel"): (False, True)}


class Tum(unittest.TestCase):
    def test_poses_comments_blank_lines_and_commas(self):
        with tempfile.TemporaryDirectory() as d:
            path = tum_file(d, "# timestamp tx ty tz qx qy qz qw\n\n"
                               "2.0 1.0 2.0 0.5 0 0 0.7071068 0.7071068  # a turn\n"
                               "1.0,0.0,0.0,0.0,0,0,0,1\n"
                               "3.0 0 0 0 0 0 1 0\n")
            ref = replay.read_tum(path)
        self.assertEqual(ref.times, [1.0, 2.0, 3.0])
        close(self, ref.poses[0], (0.0, 0.0, 0.0))
        close(self, ref.poses[1], (1.0, 2.0, math.pi / 2))
        close(self, ref.poses[2], (0.0, 0.0, math.pi))

    def test_bad_lines_name_the_file_and_line(self):
        cases = {"1 2 3\n": "expected 8 numbers",
                 "1 2 3 4 5 6 7 8 9\n": "got 9 field",
                 "1 x 3 4 0 0 0 1\n": "not a number",
                 "1 nan 3 4 0 0 0 1\n": "not finite",
                 "1 2 3 4 0 0 0 0\n": "quaternion is zero",
                 "# only a comment\n": "no pose"}
        with tempfile.TemporaryDirectory() as d:
            for text, message in cases.items():
                path = tum_file(d, "0 0 0 0 0 0 0 1\n" + text
                                if message != "no pose" else text)
                with self.assertRaises(UsageError) as e:
                    replay.read_tum(path)
                self.assertIn(message, str(e.exception))
                self.assertIn(path, str(e.exception))
                if message != "no pose":
                    self.assertIn(":2:", str(e.exception))
            with self.assertRaises(UsageError):
                replay.read_tum(os.path.join(d, "absent.tum"))

    def test_a_reference_that_does_not_overlap_the_scans_is_refused(self):
        ref = replay.Trajectory([(100.0, (0, 0, 0)), (101.0, (0, 0, 0))])
        with self.assertRaises(UsageError) as e:
            replay.check_overlap(ref, [1.0, 2.0, 50.0], "--reference r.tum")
        self.assertIn("no overlap", str(e.exception))
        replay.check_overlap(ref, [1.0, 100.5, 150.0], "--reference r.tum")


class Association(unittest.TestCase):
    ref = replay.Trajectory([(0.0, (0.0, 0.0, 3.0)), (1.0, (1.0, 2.0, -3.0)),
                             (5.0, (5.0, 0.0, 0.0))])

    def test_a_sample_at_the_stamp_is_taken_as_it_is(self):
        close(self, self.ref.at(1.0, 0.1), (1.0, 2.0, -3.0))

    def test_interpolated_when_both_neighbours_are_within_the_tolerance(self):
        x, y, yaw = self.ref.at(0.25, 0.8)
        self.assertAlmostEqual(x, 0.25)
        self.assertAlmostEqual(y, 0.5)
        # 3.0 -> -3.0 rad is 0.28 rad across pi, not 6 rad the other way round
        self.assertAlmostEqual(metrics.angle_diff(yaw, 3.0), 0.25 * (2 * math.pi - 6.0))

    def test_the_nearest_within_the_tolerance_when_the_other_neighbour_is_too_far(self):
        close(self, self.ref.at(1.05, 0.1), (1.0, 2.0, -3.0))
        close(self, self.ref.at(4.95, 0.1), (5.0, 0.0, 0.0))
        close(self, self.ref.at(-0.05, 0.1), (0.0, 0.0, 3.0))
        close(self, self.ref.at(5.1, 0.1), (5.0, 0.0, 0.0))

    def test_none_when_no_sample_is_within_the_tolerance(self):
        self.assertIsNone(self.ref.at(3.0, 0.1))
        self.assertIsNone(self.ref.at(-1.0, 0.1))
        self.assertIsNone(self.ref.at(5.2, 0.1))


def odometry(t):
    """odom <- base: driving along odom's x at 1 m/s, turning at 0.1 rad/s."""
    return (t, 0.0, 0.1 * t)


class Estimates(unittest.TestCase):
    outputs = [(1.0, (10.0, 5.0, math.pi / 2)), (3.0, (10.0, 7.0, math.pi / 2))]

    def test_the_published_pose_at_its_stamp(self):
        close(self, replay.estimate_at(self.outputs, 3.0, odometry), (10.0, 7.0, math.pi / 2))

    def test_none_before_the_first_pose(self):
        self.assertIsNone(replay.estimate_at(self.outputs, 0.5, odometry))
        self.assertIsNone(replay.estimate_at([], 0.5, odometry))

    def test_carried_forward_by_the_odometry_between_updates(self):
        # From t = 1 to 2 the base moved odometry(1)^-1 * odometry(2) in its own frame; the
        # map frame is the odom frame turned by 90 degrees at (10, 5).
        est = replay.estimate_at(self.outputs, 2.0, odometry)
        step = metrics.relative(odometry(1.0), odometry(2.0))
        close(self, est, replay.compose((10.0, 5.0, math.pi / 2), step))
        self.assertAlmostEqual(est[0], 10.0 - step[1])
        self.assertAlmostEqual(est[1], 5.0 + step[0])
        self.assertAlmostEqual(est[2], math.pi / 2 + 0.1)

    def test_samples_only_where_the_reference_is(self):
        ref = replay.Trajectory([(1.0, (10.0, 5.0, math.pi / 2)), (2.0, (10.0, 6.0, 0.0)),
                                 (9.0, (0.0, 0.0, 0.0))])
        samples = replay.samples_for([0.5, 1.0, 2.0, 4.0], ref, 0.1, self.outputs, odometry)
        self.assertEqual([s[0] for s in samples], [1.0, 2.0])
        self.assertEqual(samples[0][2], (10.0, 5.0, math.pi / 2))


class Metrics(unittest.TestCase):
    def samples(self):
        truth = (0.0, 0.0, 0.0)
        # a global start: lost, then 0.1 m / 0.05 rad off from t = 2 on, one 0.3 m outlier
        out = [(0.0, truth, None), (1.0, truth, (8.0, 6.0, 2.0))]
        for i in range(2, 12):
            out.append((float(i), truth, (0.1, 0.0, 0.05)))
        out.append((12.0, truth, (0.0, 0.3, 0.0)))
        return out

    def test_the_row_of_the_contract(self):
        row = replay.metrics_row("mcl", self.samples(), 0.0, cpu_s=1.5, updates=11)
        errors = [10.0] + [0.1] * 10 + [0.3]
        self.assertEqual(row["localiser"], "mcl")
        self.assertEqual(row["estimates"], 12)
        self.assertAlmostEqual(row["rmse_pos_m"],
                               math.sqrt(sum(e * e for e in errors) / len(errors)))
        self.assertAlmostEqual(row["mean_pos_m"], sum(errors) / len(errors))
        self.assertAlmostEqual(row["max_pos_err_m"], 10.0)
        yaws = [2.0] + [0.05] * 10 + [0.0]
        self.assertAlmostEqual(row["rmse_yaw_rad"], math.sqrt(sum(y * y for y in yaws) / 12))
        self.assertAlmostEqual(row["within_25cm"], 10 / 12)
        self.assertAlmostEqual(row["first_fix_s"], 2.0)
        self.assertAlmostEqual(row["rmse_after_fix_m"], math.sqrt((10 * 0.01 + 0.09) / 11))
        self.assertAlmostEqual(row["final_pos_err_m"], 0.3)
        self.assertEqual((row["cpu_s"], row["updates"]), (1.5, 11))
        for column in ("localiser", "estimates", "rmse_pos_m", "mean_pos_m", "max_pos_err_m",
                       "rmse_yaw_rad", "within_25cm", "first_fix_s", "cpu_s"):
            self.assertIn(column, replay.COLUMNS)

    def test_first_fix_is_counted_from_t0_and_none_when_never_held(self):
        self.assertAlmostEqual(replay.metrics_row("mcl", self.samples(), -3.0)["first_fix_s"],
                               5.0)
        short = self.samples()[:3]  # within for one sample: not held 2 s
        self.assertIsNone(replay.metrics_row("mcl", short, 0.0)["first_fix_s"])

    def test_no_estimate_at_all(self):
        row = replay.metrics_row("ekf", [(0.0, (0, 0, 0), None)], 0.0)
        self.assertEqual(row["estimates"], 0)
        for column in ("rmse_pos_m", "mean_pos_m", "max_pos_err_m", "within_25cm",
                       "first_fix_s", "rmse_after_fix_m"):
            self.assertIsNone(row[column])

    def test_the_csv_reads_back(self):
        rows = [replay.metrics_row("mcl", self.samples(), 0.0, cpu_s=1.25, start="global"),
                replay.metrics_row("ekf", [(0.0, (0, 0, 0), None)], 0.0)]
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "replay.csv")
            replay.write_csv(path, rows)
            with open(path) as f:
                header = f.readline().strip().split(",")
            back = replay.read_csv(path)
        self.assertEqual(header[:9], ["localiser", "estimates", "rmse_pos_m", "mean_pos_m",
                                      "max_pos_err_m", "rmse_yaw_rad", "within_25cm",
                                      "first_fix_s", "cpu_s"])
        self.assertEqual([r["localiser"] for r in back], ["mcl", "ekf"])
        self.assertEqual(back[0]["estimates"], 12)
        self.assertAlmostEqual(back[0]["rmse_pos_m"], rows[0]["rmse_pos_m"], places=4)
        self.assertEqual(back[0]["start"], "global")
        self.assertIsNone(back[1]["rmse_pos_m"])


class Timeline(unittest.TestCase):
    def timeline(self):
        transforms = [("base_footprint", "base_link", 0.0, (0.0, 0.0, 0.0), True),
                      ("base_link", "laser", 0.0, (0.2, 0.0, math.pi), True)]
        transforms += [("odom", "base_footprint", float(t), (float(t), 0.0, 0.0), False)
                       for t in range(5)]
        transforms.append(("map", "odom", 0.0, (1.0, 1.0, 0.0), False))
        return replay.TfTimeline.of(transforms, dropped=[("map", "odom")])

    def test_a_chain_of_static_and_moving_edges_interpolated_in_time(self):
        tl = self.timeline()
        close(self, tl.lookup("odom", "base_footprint", 2.5), (2.5, 0.0, 0.0))
        close(self, tl.lookup("odom", "laser", 1.0), (1.2, 0.0, math.pi))
        close(self, tl.lookup("base_link", "laser", 7.0), (0.2, 0.0, math.pi))
        close(self, tl.lookup("laser", "odom", 1.0), (1.2, 0.0, math.pi))

    def test_held_beyond_its_ends_and_none_between_unconnected_frames(self):
        tl = self.timeline()
        close(self, tl.lookup("odom", "base_footprint", 9.0), (4.0, 0.0, 0.0))
        self.assertIsNone(tl.lookup("map", "laser", 1.0))

    def test_a_second_parent_is_ignored(self):
        tl = replay.TfTimeline()
        tl.add("odom", "base", 0.0, (1.0, 0.0, 0.0))
        tl.add("map", "base", 0.0, (5.0, 0.0, 0.0))
        close(self, tl.lookup("odom", "base", 0.0), (1.0, 0.0, 0.0))


class Frames(unittest.TestCase):
    def test_an_aces_like_bag(self):
        s = replay.detect(description(ACES_TF))
        self.assertEqual((s["scan_topic"], s["laser_frame"], s["base_frame"], s["odom_frame"]),
                         ("/scan", "laser", "base_link", "odom"))
        self.assertEqual(s["dropped"], [])

    def test_rep105_names_the_base_is_the_child_of_the_moving_edge(self):
        desc = description(REP105_TF, scans={"/base_scan": {"laser_link": 4}})
        s = replay.detect(desc)
        self.assertEqual((s["scan_topic"], s["laser_frame"], s["base_frame"], s["odom_frame"]),
                         ("/base_scan", "laser_link", "base_footprint", "odom"))
        self.assertEqual(s["chain"], ["laser_link", "base_link", "base_footprint", "odom"])

    def test_a_recorded_localisers_map_to_odom_is_not_played(self):
        tf = dict(ACES_TF)
        tf[("map", "odom")] = (False, True)
        s = replay.detect(description(tf))
        self.assertEqual((s["base_frame"], s["odom_frame"]), ("base_link", "odom"))
        self.assertEqual(s["dropped"], [("map", "odom")])
        self.assertTrue(any("map -> odom" in n for n in s["notes"]))

    def test_overrides(self):
        desc = description(REP105_TF, scans={"/base_scan": {"laser_link": 4}})
        s = replay.detect(desc, base_frame="base_link")
        self.assertEqual((s["base_frame"], s["odom_frame"]), ("base_link", "odom"))
        s = replay.detect(desc, odom_frame="base_footprint")
        self.assertEqual((s["base_frame"], s["odom_frame"]), ("base_link", "base_footprint"))
        for kwargs in ({"base_frame": "camera_link"}, {"odom_frame": "map"},
                       {"odom_frame": "base_link", "base_frame": "base_footprint"},
                       {"scan_topic": "/scan"}):
            with self.assertRaises(UsageError):
                replay.detect(desc, **kwargs)

    def test_two_parents_need_the_odometry_named(self):
        tf = dict(ACES_TF)
        tf[("map", "base_link")] = (False, True)
        with self.assertRaises(UsageError) as e:
            replay.detect(description(tf))
        self.assertIn("--odom-frame", str(e.exception))
        self.assertEqual(replay.detect(description(tf), odom_frame="odom")["dropped"],
                         [("map", "base_link")])

    def test_the_scan_topic(self):
        two = description(ACES_TF, scans={"/scan": {"laser": 3}, "/scan_rear": {"laser": 3}})
        with self.assertRaises(UsageError) as e:
            replay.detect(two)
        self.assertIn("--scan-topic", str(e.exception))
        self.assertEqual(replay.detect(two, scan_topic="/scan_rear")["scan_topic"], "/scan_rear")
        odom_topic = {"/odom": {"type": "nav_msgs/Odometry", "count": 3}}
        with self.assertRaises(UsageError):
            replay.detect(description(ACES_TF, topics=odom_topic), scan_topic="/odom")

    def test_bags_that_cannot_be_replayed(self):
        cases = [
            (description(ACES_TF, scans={}), "no sensor_msgs/LaserScan"),
            (description({("base_link", "laser"): (True, False)}), "no /tf"),
            (description(ACES_TF, scans={"/scan": {"lidar": 3}}), "neither /tf nor /tf_static"),
            (description(ACES_TF, scans={"/scan": {"laser": 3, "laser2": 1}}), "one laser frame"),
            (description({("odom", "base_link"): (False, True),
                          ("base_link", "laser"): (True, False),
                          ("odom", "x"): (False, True),
                          ("laser", "y"): (True, False)}, scans={"/scan": {"y": 1}}), None),
        ]
        for desc, message in cases:
            if message is None:
                self.assertEqual(replay.detect(desc)["base_frame"], "base_link")
                continue
            with self.assertRaises(UsageError) as e:
                replay.detect(desc)
            self.assertIn(message, str(e.exception))

    def test_static_only_odometry_is_refused(self):
        tf = {("odom", "base_link"): (True, False), ("base_link", "laser"): (True, False),
              ("odom", "wheel"): (False, True)}
        with self.assertRaises(UsageError) as e:
            replay.detect(description(tf))
        self.assertIn("no odometry", str(e.exception))

    def test_the_reference_topic(self):
        gt = {"/ground_truth": {"type": "nav_msgs/Odometry", "count": 3},
              "/mocap": {"type": "geometry_msgs/PoseStamped", "count": 3}}
        desc = description(ACES_TF, topics=gt)
        self.assertEqual(replay.reference_topic(desc, None), "/ground_truth")
        self.assertEqual(replay.reference_topic(desc, "/mocap"), "/mocap")
        for requested, message in (("/nope", "not a topic"), ("/scan", "not one of")):
            with self.assertRaises(UsageError) as e:
                replay.reference_topic(desc, requested)
            self.assertIn(message, str(e.exception))
        with self.assertRaises(UsageError) as e:
            replay.reference_topic(description(ACES_TF), None)
        self.assertIn("--reference", str(e.exception))


class Command(unittest.TestCase):
    def run_main(self, argv):
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            rc = replay.main(argv)
        return rc, err.getvalue()

    def test_bad_input_is_one_line_exit_2_and_nothing_written(self):
        with tempfile.TemporaryDirectory() as d:
            bag = os.path.join(d, "empty.bag")
            open(bag, "w").close()
            out = os.path.join(d, "out")
            cases = [(["--bag", os.path.join(d, "no.bag"), "--map", ARENA_MAP], "no such file"),
                     (["--bag", bag, "--map", os.path.join(d, "no.yaml")], "no such file"),
                     (["--bag", bag, "--map", bag], "--map"),
                     (["--bag", bag, "--map", ARENA_MAP, "--max-dt", "0"], "--max-dt"),
                     (["--bag", bag, "--map", ARENA_MAP, "--set", "mcl.nope=1"], "nope"),
                     (["--bag", bag, "--map", ARENA_MAP, "--set", "odom_alpha1"], "LOCALISER")]
            for argv, message in cases:
                rc, err = self.run_main(argv + ["--localiser", "mcl", "--out", out])
                self.assertEqual(rc, 2, err)
                self.assertIn(message, err)
                self.assertEqual(len(err.strip().splitlines()), 1, err)
                self.assertFalse(os.path.exists(out))
            rc, err = self.run_main(["--bag", bag, "--map", ARENA_MAP, "--localiser", "ekf",
                                     "--global", "--out", out])
            self.assertEqual(rc, 2)
            self.assertIn("EKF cannot localise globally", err)
            self.assertFalse(os.path.exists(out))

    def test_set_reads_values_as_yaml(self):
        got = replay.parse_set(["mcl.odom_alpha1=0.05", "mcl.laser_model_type=beam",
                                "ekf.use_laser=false"], ["mcl", "ekf"])
        self.assertEqual(got, {"mcl": {"odom_alpha1": 0.05, "laser_model_type": "beam"},
                               "ekf": {"use_laser": False}})
        self.assertEqual(replay.parse_set(["ekf.use_laser=false"], ["mcl"]), {})


if __name__ == "__main__":
    unittest.main()
