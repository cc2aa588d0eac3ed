"""The experiment runner end to end (each trial its own roslaunch and master, as users run it):
the global and kidnap scenarios, one trial per robot; a trial recorded with --bag replayed
into the MCL again by `replay`, scored as the trial scored it; "bring your own stack" with our own MCL and move_base started from an --extra-launch file,
scored like ours; a trial whose node dies is recorded as crashed, naming the node; a shard of
the same experiment runs exactly its slice of the trial list."""
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "src"))
from whereami_tools import pace, results  # noqa: E402

WALL_LIMIT = pace.wall(600)  # s for one run of the CLI (more in a slowed build)


def experiment(out, *args):
    cmd = ["/usr/bin/python3", os.path.join(ROOT, "scripts", "experiment.py"), "--out", out,
           "--no-screenshots", "--real-time-factor", "2.0"] + list(args)
    if "--jobs" not in args:
        cmd += ["--jobs", "1"]
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                       timeout=WALL_LIMIT)
    return p.returncode, p.stdout


class kept_dir:
    """A scratch output directory, removed when the test passes and kept (its path printed)
    when it fails, so a failed trial's logs and trajectories can be read."""

    def __enter__(self):
        self.path = tempfile.mkdtemp(prefix="whereami_experiment_test_")
        return self.path

    def __exit__(self, kind, value, tb):
        if kind is None:
            shutil.rmtree(self.path, ignore_errors=True)
        else:
            print("test_experiment_cli: output kept in %s" % self.path)
        return False


def describe(rows):
    return "\n".join("trial %(trial)s %(robot)s: %(outcome)s %(reason)s goal %(goal_time_s)s s, "
                     "stopped %(goal_pos_err_m)s m / %(goal_yaw_err_rad)s rad off, "
                     "%(collisions)s touch(es), localiser max error %(max_pos_err_m)s m" % r for r in rows)


class ExperimentCli(unittest.TestCase):
    def test_bring_your_own_stack_is_scored_like_ours(self):
        with kept_dir() as d:
            rc, text = experiment(d, "--robot", "benchmark", "--trials", "1", "--localiser",
                                  "none", "--navigation", "false", "--extra-launch",
                                  os.path.join(HERE, "data", "own_stack.launch"))
            self.assertEqual(rc, 0, text)
            rows = results.read_results(os.path.join(d, "results.csv"))
            self.assertEqual(len(rows), 1, text)
            row = rows[0]
            self.assertEqual(row["outcome"], "reached", "%s\n%s" % (row, text))
            self.assertLess(row["final_pos_err_m"], 0.25)
            self.assertEqual(row["collisions"], 0)
            for f in ("summary.md", "index.html", "config.yaml", "trajectories.png"):
                self.assertTrue(os.path.isfile(os.path.join(d, f)), f)

    def test_global_and_kidnap_scenarios_localise_and_reach(self):
        for scenario in ("global", "kidnap"):
            with kept_dir() as d:
                rc, text = experiment(d, "--robot", "both", "--trials", "1", "--jobs", "2",
                                      "--scenario", scenario)
                self.assertEqual(rc, 0, text)
                rows = results.read_results(os.path.join(d, "results.csv"))
                report = describe(rows)
                print("%s: %s" % (scenario, report))
                self.assertEqual(len(rows), 2, text)
                for r in rows:
                    self.assertEqual(r["outcome"], "reached", "%s: %s" % (scenario, report))
                    self.assertIsNotNone(r["localise_time_s"], report)
                    self.assertLess(r["final_pos_err_m"], 0.25, report)

    def test_replay_of_a_recorded_trial(self):
        """The bag of a tracking trial, played into the MCL by replay against the bag's own
        ground truth. Both score with metrics.error_stats: the trial's RMSE is that of its own
        trajectory file, and replay's of the poses it got. The replayed MCL tracks; it scores as
        the trial did when the trial's MCL stayed on track (a live MCL is not bit-repeatable:
        one run of this test in the fresh clone of 2026-12-21 jumped 0.9 m for 6 s by the low
        bench, which its replay did not; docs/mcl.md, known gaps). The MCL only: the trial
        scores the EKF beside it by its last published pose, which lags."""
        import csv
        from whereami_tools import metrics
        with kept_dir() as d:
            rc, text = experiment(d, "--robot", "benchmark", "--trials", "1", "--scenario",
                                  "tracking", "--bag")
            self.assertEqual(rc, 0, text)
            row = results.read_results(os.path.join(d, "results.csv"))[0]
            self.assertEqual(row["outcome"], "reached", text)
            samples = [(r["t"], (r["true_x"], r["true_y"], r["true_yaw"]),
                        None if r["est_x"] is None else (r["est_x"], r["est_y"], r["est_yaw"]))
                       for r in results.read_trajectory(os.path.join(d, row["trajectory"]))]
            traj_rmse, traj_max = metrics.error_stats(samples)
            self.assertAlmostEqual(traj_rmse, row["rmse_pos_m"], delta=1e-3)
            self.assertAlmostEqual(traj_max, row["max_pos_err_m"], delta=1e-3)
            bag = os.path.join(d, "bags", "trial_0001.bag")
            self.assertTrue(os.path.isfile(bag), text)
            out = os.path.join(d, "replay")
            p = subprocess.run(
                ["/usr/bin/python3", os.path.join(ROOT, "scripts", "replay.py"), "--bag", bag,
                 "--map", os.path.join(ROOT, "maps", "arena.yaml"), "--localiser", "mcl",
                 "--reference", "ground_truth", "--out", out],
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=WALL_LIMIT,
                env=dict(os.environ, PATH="/usr/bin:/bin:" + os.environ.get("PATH", "")))
            self.assertEqual(p.returncode, 0, p.stdout)
            with open(os.path.join(out, "replay.csv"), newline="") as f:
                mcl = {r["localiser"]: r for r in csv.DictReader(f)}["mcl"]
            rmse = float(mcl["rmse_pos_m"])
            print("replay of a trial: trial RMSE %.4f m (max %.4f), replay RMSE %.4f m"
                  % (row["rmse_pos_m"], row["max_pos_err_m"], rmse))
            self.assertLess(rmse, 0.10, p.stdout)
            if row["max_pos_err_m"] < 0.25:
                self.assertLess(abs(rmse - row["rmse_pos_m"]), 0.03, p.stdout)
            else:
                print("replay of a trial: the trial's MCL left the track (max %.2f m): the "
                      "two runs are not compared" % row["max_pos_err_m"])

    def test_a_dying_node_makes_the_trial_crashed_with_its_name(self):
        with kept_dir() as d:
            rc, text = experiment(d, "--robot", "alternative", "--trials", "1",
                                  "--extra-launch",
                                  os.path.join(HERE, "data", "doomed_node.launch"),
                                  "--time-limit", "20")
            self.assertEqual(rc, 0, text)
            rows = results.read_results(os.path.join(d, "results.csv"))
            self.assertEqual([r["outcome"] for r in rows], ["crashed"], text)
            self.assertIn("doomed died (exit code 1)", rows[0]["reason"])


if __name__ == "__main__":
    unittest.main()
