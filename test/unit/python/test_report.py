"""whereami_tools.results (results.csv, trajectory CSVs) and whereami_tools.report (summary.md,
plots, index.html) on synthetic, seeded trials in temporary directories."""
import math
import os
import random
import subprocess
import sys
import tempfile
import unittest
import warnings

from whereami_tools import report, results, stats

SRC = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..", "src"))
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def make_row(**fields):
    row = dict(trial=1, robot="benchmark", localiser="mcl", scenario="paper", seed=1001,
               outcome="reached", localise_time_s=0.5, goal_time_s=90.0)
    row.update(fields)
    return row


def synthetic_rows(seed=7, beside=None):
    """benchmark: 10 trials, 9 reached in ~96 s; alternative: 10 trials, 3 reached in ~81 s."""
    rng = random.Random(seed)
    rows = []
    for trial in range(1, 11):
        for robot, reached_trials, goal_mean in (("benchmark", set(range(1, 10)), 96.0),
                                                  ("alternative", {2, 5, 9}, 81.0)):
            reached = trial in reached_trials
            rows.append(make_row(
                trial=trial, robot=robot, seed=1000 + trial,
                outcome="reached" if reached else "stuck",
                localise_time_s=round(rng.uniform(0.3, 0.6), 3),
                goal_time_s=round(rng.gauss(goal_mean, 1.5), 2) if reached else None,
                final_pos_err_m=round(rng.uniform(0.01, 0.1), 4),
                final_yaw_err_rad=round(rng.uniform(0.0, 0.05), 4),
                rmse_pos_m=round(rng.uniform(0.02, 0.08), 4), collisions=0,
                recoveries=0 if reached else 2,
                reason=None if reached else "no progress for 30 s near (%d, 1)" % trial,
                beside=beside, beside_rmse_pos_m=0.2 if beside else None,
                beside_final_pos_err_m=0.3 if beside else None))
    return rows


def write_tiny_map(directory, negate=0):
    """A 20 x 10 cell P5 PGM at 0.1 m: free (254) inside, a wall (0) along the top row."""
    width, height = 20, 10
    pixels = bytearray([254] * (width * height))
    for x in range(width):
        pixels[x] = 0
    with open(os.path.join(directory, "tiny.pgm"), "wb") as f:
        f.write(b"P5\n# tiny test map\n%d %d\n255\n" % (width, height) + bytes(pixels))
    path = os.path.join(directory, "tiny.yaml")
    with open(path, "w") as f:
        f.write("image: tiny.pgm\nresolution: 0.1\norigin: [-1.0, -0.5, 0.0]\nnegate: %d\n"
                "occupied_thresh: 0.65\nfree_thresh: 0.196\n" % negate)
    return path


def write_synthetic_trajectories(out_dir, rows):
    for index, row in enumerate(rows):
        samples = []
        for k in range(60):
            t = 0.1 * k
            x, y = -0.8 + 0.025 * k, 0.1 * math.sin(0.1 * k + index)
            error = 0.5 * math.exp(-k / 10.0) + 0.01
            estimate = (x + error, y, 0.01) if k >= 3 else (None, None, None)
            samples.append((t, x, y, 0.0) + estimate + (x - error, y, 0.0))
        row["trajectory"] = "trajectories/trial_%d_%s.csv" % (row["trial"], row["robot"])
        results.write_trajectory(os.path.join(out_dir, row["trajectory"]), samples)
        row.update(start_x=-0.8, start_y=0.0, goal_x=0.7, goal_y=0.0)


class ResultsCsv(unittest.TestCase):
    def test_columns_keep_the_public_contract_first(self):
        self.assertEqual(results.COLUMNS[:16], (
            "trial", "robot", "localiser", "scenario", "seed", "outcome", "localise_time_s",
            "goal_time_s", "final_pos_err_m", "final_yaw_err_rad", "rmse_pos_m", "max_pos_err_m",
            "path_length_m", "collisions", "recoveries", "wall_time_s"))
        self.assertEqual(len(set(results.COLUMNS)), len(results.COLUMNS), "a column twice")
        for extra in ("reason", "beside", "trajectory", "goal_pos_err_m"):
            self.assertIn(extra, results.COLUMNS[16:])

    def test_round_trip_with_missing_values(self):
        rows = [make_row(collisions=2, recoveries=0, final_pos_err_m=0.123456, reason=None),
                make_row(trial=2, outcome="aborted", localise_time_s=None, goal_time_s=None,
                         reason='planner: "no path", goal in a wall', wall_time_s=float("nan"))]
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "results.csv")
            results.write_results(path, rows)
            back = results.read_results(path)
            self.assertEqual(os.listdir(d), ["results.csv"])
            with open(path) as f:
                self.assertEqual(f.readline().strip(), ",".join(results.COLUMNS))
        self.assertEqual(len(back), 2)
        self.assertEqual(set(back[0]), set(results.COLUMNS))
        self.assertIsInstance(back[0]["trial"], int)
        self.assertIsInstance(back[0]["seed"], int)
        self.assertIsInstance(back[0]["collisions"], int)
        self.assertEqual(back[0]["collisions"], 2)
        self.assertEqual(back[0]["recoveries"], 0)
        self.assertIsInstance(back[0]["goal_time_s"], float)
        self.assertAlmostEqual(back[0]["final_pos_err_m"], 0.1235, places=9)
        self.assertIsNone(back[0]["reason"])
        self.assertIsNone(back[0]["beside"])
        self.assertIsNone(back[1]["localise_time_s"])
        self.assertIsNone(back[1]["wall_time_s"])
        self.assertEqual(back[1]["reason"], 'planner: "no path", goal in a wall')
        self.assertEqual(back[1]["outcome"], "aborted")

    def test_unknown_outcome_is_refused_on_write_naming_the_row(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "results.csv")
            with self.assertRaisesRegex(ValueError, r"row 2.*trial 7.*'lost'"):
                results.write_results(path, [make_row(), make_row(trial=7, outcome="lost")])
            self.assertFalse(os.path.exists(path))
            with self.assertRaises(ValueError):
                results.append_row(path, make_row(outcome=None))

    def test_unknown_outcome_is_refused_on_read(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "results.csv")
            results.write_results(path, [make_row()])
            with open(path) as f:
                text = f.read()
            with open(path, "w") as f:
                f.write(text.replace(",reached,", ",lost,"))
            with self.assertRaisesRegex(ValueError, r"row 1.*'lost'"):
                results.read_results(path)

    def test_unknown_column_is_refused(self):
        with tempfile.TemporaryDirectory() as d:
            with self.assertRaisesRegex(ValueError, "goal_time"):
                results.write_results(os.path.join(d, "r.csv"), [make_row(goal_time=3.0)])

    def test_append_row_creates_the_header_once(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "results.csv")
            for trial in (1, 2, 3):
                results.append_row(path, make_row(trial=trial))
            with open(path) as f:
                lines = f.read().splitlines()
            self.assertEqual(len(lines), 4)
            self.assertEqual([r["trial"] for r in results.read_results(path)], [1, 2, 3])

    def test_a_killed_run_keeps_its_finished_rows(self):
        script = ("import os, signal\n"
                  "from whereami_tools import results\n"
                  "for trial in (1, 2):\n"
                  "    results.append_row(PATH, dict(trial=trial, robot='benchmark', "
                  "outcome='reached', goal_time_s=90.0 + trial))\n"
                  "with open(PATH, 'a') as f:\n"
                  "    f.write('3,benchmark,mcl,pap')\n"
                  "    f.flush()\n"
                  "    os.kill(os.getpid(), signal.SIGKILL)\n")
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "results.csv")
            env = dict(os.environ, PYTHONPATH=SRC)
            proc = subprocess.run([sys.executable, "-c", script.replace("PATH", repr(path))],
                                  env=env, stderr=subprocess.PIPE)
            self.assertNotEqual(proc.returncode, 0)
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                kept = results.read_results(path)
            self.assertEqual([(r["trial"], r["goal_time_s"]) for r in kept], [(1, 91.0), (2, 92.0)])
            self.assertTrue(any("half-written" in str(w.message) for w in caught))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                results.append_row(path, make_row(trial=3, outcome="timeout", goal_time_s=None))
            self.assertEqual([r["trial"] for r in results.read_results(path)], [1, 2, 3])

    def test_trajectory_round_trip(self):
        samples = [(0.0, 1.0, 2.0, 0.5), (0.1, 1.1, 2.0, 0.5, 1.05, 2.01, 0.49),
                   dict(t=0.2, true_x=1.2, true_y=2.0, true_yaw=0.5, est_x=1.2, est_y=2.0,
                        est_yaw=0.5, beside_x=1.3, beside_y=2.1, beside_yaw=0.4)]
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "sub", "traj.csv")
            results.write_trajectory(path, samples)
            back = results.read_trajectory(path)
            with self.assertRaises(ValueError):
                results.write_trajectory(path, [(0.0, 1.0)])
            self.assertEqual(len(results.read_trajectory(path)), 3)
        self.assertEqual(len(back), 3)
        self.assertEqual(tuple(back[0]), results.TRAJ_COLUMNS)
        self.assertIsNone(back[0]["est_x"])
        self.assertIsNone(back[1]["beside_yaw"])
        self.assertAlmostEqual(back[1]["est_x"], 1.05)
        self.assertAlmostEqual(back[2]["beside_yaw"], 0.4)


class PaperTable4(unittest.TestCase):
    def test_values_read_from_the_paper(self):
        self.assertEqual([t and t[1] for t in report.PAPER_TABLE4["benchmark"]],
                         [96.0, 96.0, None, 97.0, None])
        self.assertEqual([t and t[0] for t in report.PAPER_TABLE4["alternative"]],
                         [None, None, None, 0.39, 0.36])

    def test_its_averages_are_the_papers_text(self):
        rows = report.paper_rows()
        for robot, localise, goal, reached in (("benchmark", 0.49, 96.33, 3),
                                               ("alternative", 0.375, 81.0, 2)):
            mine = [r for r in rows if r["robot"] == robot and r["outcome"] == "reached"]
            self.assertEqual(len(mine), reached)
            self.assertAlmostEqual(stats.describe([r["localise_time_s"] for r in mine])["mean"],
                                   localise, places=3)
            self.assertAlmostEqual(stats.describe([r["goal_time_s"] for r in mine])["mean"], goal,
                                   places=2)


class Summary(unittest.TestCase):
    CONFIG = dict(robots=["benchmark", "alternative"], localiser="mcl", scenario="paper",
                  trials=10, seed=1, world="/somewhere/worlds/arena.yaml", real_time_factor=2.0)

    def test_counts_rates_and_table4(self):
        text = report.summary_markdown(synthetic_rows(), self.CONFIG)
        self.assertIn("**localiser** mcl", text)
        self.assertIn("**world** arena.yaml", text)
        self.assertIn("| Trial | Benchmark: localisation (s) | goal (s) | Alternative: "
                      "localisation (s) | goal (s) |", text)
        row10 = [line for line in text.splitlines() if line.startswith("| 10 |")][0]
        self.assertEqual(row10.count("stuck"), 2)
        self.assertIn("| benchmark | 9 | 1 | 0 | 0 | 0 | 0 | 10 |", text)
        self.assertIn("| alternative | 3 | 7 | 0 | 0 | 0 | 0 | 10 |", text)
        lo, hi = stats.wilson_interval(9, 10)
        self.assertEqual((round(100 * lo), round(100 * hi)), (60, 98))
        self.assertIn("| 10 | 10 | 9 | 90 % [60, 98] |", text)
        self.assertIn("| 10 | 10 | 3 | 30 % [11, 60] |", text)
        self.assertIn("| benchmark (paper) | amcl | 5 | 5 | 3 | 60 % [23, 88] | 0.490", text)
        self.assertIn("| alternative (paper) | amcl | 5 | 5 | 2 | 40 % [12, 77] | 0.375", text)
        self.assertIn("96.3 \u00b1 0.6 (96.0)", text)
        self.assertIn("- trial 10, benchmark (mcl): stuck \u2014 no progress for 30 s near (10, 1)",
                      text)

    def test_the_papers_questions_are_answered_with_p_values(self):
        rows = synthetic_rows()
        text = report.summary_markdown(rows, self.CONFIG)
        fisher_p = stats.fisher_exact(1, 9, 7, 3)
        self.assertLess(fisher_p, 0.05)
        self.assertIn("| Fisher's exact, not reached vs reached | %.3f | 1.00 |" % fisher_p, text)
        self.assertIn("The alternative robot fails to reach the goal more often than the "
                      "benchmark (benchmark 1/10, alternative 7/10 not reached, p = %.3f)"
                      % fisher_p, text)
        benchmark = [r["goal_time_s"] for r in rows
                     if r["robot"] == "benchmark" and r["goal_time_s"]]
        alternative = [r["goal_time_s"] for r in rows
                       if r["robot"] == "alternative" and r["goal_time_s"]]
        _, goal_p = stats.mann_whitney_u(benchmark, alternative)
        self.assertAlmostEqual(goal_p, 2.0 / math.comb(12, 3))
        self.assertIn("| %.3f | 0.13 |" % goal_p, text)
        self.assertIn("The alternative robot is faster than the benchmark at time to goal", text)
        self.assertIn("The paper's trials: No evidence that the two differ in how often they "
                      "fail to reach the goal (benchmark 2/5, alternative 3/5 not reached, "
                      "p = 1.00).", text)
        self.assertIn("no result could have reached the 0.05 level", text)

    def test_degenerate_comparisons_say_why(self):
        one_robot = [r for r in synthetic_rows() if r["robot"] == "benchmark"]
        text = report.summary_markdown(one_robot, dict(robots=["benchmark"]))
        self.assertIn("Only one robot (benchmark) was run", text)
        everyone_reached = [make_row(trial=t, robot=robot, goal_time_s=90.0 + t)
                            for t in (1, 2, 3) for robot in ("benchmark", "alternative")]
        text = report.summary_markdown(everyone_reached, self.CONFIG)
        self.assertIn("Every trial of both reached the goal", text)
        self.assertIn("Every trial reached the goal.", text)
        one_reached = everyone_reached[:2] + [make_row(trial=2, robot="alternative",
                                                       outcome="collision", goal_time_s=None)]
        text = report.summary_markdown(one_reached, self.CONFIG)
        self.assertIn("Too few times to compare time to goal (benchmark 1, alternative 1", text)
        self.assertIn("| 2 |  |  | 0.50 | collision |", text)

    def test_beside_localiser_gets_a_head_to_head_table(self):
        without = report.summary_markdown(synthetic_rows(), self.CONFIG)
        self.assertNotIn("Localisers side by side", without)
        text = report.summary_markdown(synthetic_rows(beside="ekf"), self.CONFIG)
        self.assertIn("## Localisers side by side", text)
        self.assertIn("| benchmark | ekf (beside) | 10 | 0.300", text)
        self.assertIn("benchmark: mcl had the lower RMSE in 10 of 10 trials, ekf in 0.", text)

    def test_no_rows_still_writes_a_summary(self):
        text = report.summary_markdown([], {})
        self.assertIn("0 trial(s)", text)
        self.assertIn("No trials.", text)

    def test_markdown_tables_become_html_tables(self):
        page = report.markdown_to_html("# Title\n\n| a | b <c> |\n|---|---|\n| 1 | x \\| y |\n\n"
                                       "- one `two`\n")
        self.assertIn("<h1>Title</h1>", page)
        self.assertIn("<tr><th>a</th><th>b &lt;c&gt;</th></tr>", page)
        self.assertIn("<tr><td>1</td><td>x | y</td></tr>", page)
        self.assertIn("<li>one <code>two</code></li>", page)


class PlotsAndIndex(unittest.TestCase):
    def assert_png(self, path):
        self.assertTrue(os.path.isfile(path), path)
        self.assertGreater(os.path.getsize(path), 5000, path)
        with open(path, "rb") as f:
            self.assertEqual(f.read(8), PNG_SIGNATURE, path)

    def test_map_loader_reads_pgm_and_negate(self):
        with tempfile.TemporaryDirectory() as d:
            plain = report.load_map(write_tiny_map(d))
            negated = report.load_map(write_tiny_map(d, negate=1))
        self.assertEqual(plain["image"].shape, (10, 20))
        self.assertEqual(plain["extent"], [-1.0, 1.0, -0.5, 0.5])
        self.assertEqual((int(plain["image"][0, 0]), int(plain["image"][5, 5])), (0, 254))
        self.assertEqual((int(negated["image"][0, 0]), int(negated["image"][5, 5])), (255, 1))

    def test_report_writes_plots_index_and_summary(self):
        with tempfile.TemporaryDirectory() as d:
            map_yaml = write_tiny_map(d)
            rows = synthetic_rows(beside="ekf")[:6]
            write_synthetic_trajectories(d, rows)
            rows.append(make_row(trial=4, outcome="crashed", localise_time_s=None,
                                 goal_time_s=None, reason="world node died"))
            results.write_results(os.path.join(d, "results.csv"), rows)
            rows = results.read_results(os.path.join(d, "results.csv"))
            os.makedirs(os.path.join(d, "screenshots"))
            written = report.plots(d, rows, map_yaml=map_yaml)
            os.replace(written[-1], os.path.join(d, "screenshots", "rviz_benchmark.png"))

            summary = report.write_report(d, rows, Summary.CONFIG, map_yaml=map_yaml)
            names = ("trajectories.png", "error_vs_time.png", "error_cdf.png", "goal_time.png")
            for name in names:
                self.assert_png(os.path.join(d, name))
            with open(os.path.join(d, "summary.md"), encoding="utf-8") as f:
                self.assertEqual(f.read(), summary)
            with open(os.path.join(d, "index.html"), encoding="utf-8") as f:
                page = f.read()
            leftovers = [n for n in os.listdir(d) if n.endswith(".tmp")]
        self.assertEqual(leftovers, [])
        self.assertEqual([os.path.basename(p) for p in written], list(names))
        for name in names + ("screenshots/rviz_benchmark.png",):
            self.assertIn('src="%s"' % name, page)
        self.assertIn("<th>Trial</th>", page)
        self.assertIn("world node died", page)
        self.assertNotIn("http://", page)
        self.assertNotIn("https://", page)
        self.assertNotIn("<script", page)

    def test_without_trajectories_only_the_goal_time_plot(self):
        with tempfile.TemporaryDirectory() as d:
            written = report.plots(d, synthetic_rows())
            self.assertEqual([os.path.basename(p) for p in written], ["goal_time.png"])
            self.assert_png(written[0])


if __name__ == "__main__":
    unittest.main()
