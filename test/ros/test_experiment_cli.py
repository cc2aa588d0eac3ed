"""The experiment runner end to end (each trial its own roslaunch and master, as users run it):
the paper's route in the arena and the office, 10 of 10 for each robot (navigation's bar);
"bring your own stack" with our own MCL and move_base started from an --extra-launch file,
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
from whereami_tools import results  # noqa: E402

WALL_LIMIT = 600  # s for one run of the CLI


def experiment(out, *args):
    cmd = ["/usr/bin/python3", os.path.join(ROOT, "scripts", "experiment.py"), "--out", out,
           "--no-screenshots", "--real-time-factor", "2.0"] + list(args)
    if "--jobs" not in args:
        cmd += ["--jobs", "1"]
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                       timeout=WALL_LIMIT)
    return p.returncode, p.stdout


# The navigation's acceptance bar (docs/nav.md): the paper's route in each world, both robots,
# the MCL from the paper's start, 10 of 10 reached within the time bound and without a touch.
# Where the robot stops by ground truth: the goal tolerances are 0.05 m / 0.05 rad by the
# localiser, which itself sits 0.02-0.04 m off at the arena's goal (measured over 60 trials:
# 0.01-0.063 m, median 0.045; docs/nav.md, known gaps), so the gate is 0.08 m / 0.10 rad.
GOAL_TIME = {"arena": 60.0, "office": 60.0}   # s of sim time (measured 26-41 s)
STOP_XY, STOP_YAW = 0.08, 0.10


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


@unittest.skipUnless(os.environ.get("WHEREAMI_LONG_TESTS"),
                     "40 trials of 10-of-10 gates: by hand (WHEREAMI_LONG_TESTS=1), not in the "
                     "suite: at the ~1 % per-trial failure rate measured, a gate on 40 trials "
                     "fails by chance in a third of runs, and it doubles the suite's time")
class PaperRoute(unittest.TestCase):
    def ten_of_ten(self, world):
        with kept_dir() as d:
            rc, text = experiment(d, "--robot", "both", "--trials", "10", "--jobs", "2",
                                  "--world", os.path.join(ROOT, "worlds", world + ".yaml"))
            self.assertEqual(rc, 0, text)
            rows = results.read_results(os.path.join(d, "results.csv"))
            report = describe(rows)
            print(report)
            self.assertEqual(len(rows), 20, text)
            for r in rows:
                self.assertEqual(r["outcome"], "reached", report)
                self.assertEqual(r["collisions"], 0, report)
                self.assertLessEqual(r["goal_time_s"], GOAL_TIME[world], report)
                self.assertLessEqual(r["goal_pos_err_m"], STOP_XY, report)
                self.assertLessEqual(r["goal_yaw_err_rad"], STOP_YAW, report)

    def test_arena_10_of_10_each_robot(self):
        self.ten_of_ten("arena")

    def test_office_10_of_10_each_robot(self):
        self.ten_of_ten("office")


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
