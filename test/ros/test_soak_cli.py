"""`scripts/soak.py` (scripts/whereami soak) end to end, briefly: 72 s of wall time in the
office, the whole stack up, the watch sampling and sending goals. The files are written with
their columns, the soak ran its time, nothing crashed or hung, a goal was reached and both
localisers were scored (a run this short cannot judge memory growth: docs/soak.md); with
--bag, the recording holds the laser, tf and ground truth, stamped across the run. Bad
arguments are refused with exit 2 and one line."""
import csv
import os
import signal
import subprocess
import sys
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "src"))
sys.path.insert(0, HERE)  # nosetests runs from the build folder
from test_experiment_cli import kept_dir  # noqa: E402
from whereami_tools import pace  # noqa: E402

SOAK = os.path.join(ROOT, "scripts", "soak.py")


def soak(*args):
    p = subprocess.run(["/usr/bin/python3", SOAK] + list(args), stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, text=True, timeout=pace.wall(600))
    return p.returncode, p.stdout, p.stderr


class SoakCli(unittest.TestCase):
    def test_a_short_soak_records_and_judges(self):
        with kept_dir() as out:
            rc, text, err = soak("--hours", "0.02", "--out", out, "--seed", "3", "--bag")
            self.assertIn(rc, (0, 1), err + text)
            with open(os.path.join(out, "samples.csv")) as f:
                rows = list(csv.DictReader(f))
            with open(os.path.join(out, "goals.csv")) as f:
                goals = list(csv.DictReader(f))
            self.assertGreaterEqual(len(rows), 10, text)
            for col in ("wall_s", "sim_s", "mcl_sq_sum", "ekf_count", "mcl_rss_mb",
                        "move_base_cpu_s", "world_pid"):
                self.assertIn(col, rows[0])
            self.assertTrue(all(int(r["world_pid"]) > 0 and float(r["mcl_rss_mb"]) > 1.0
                                for r in rows), "every node's pid and RSS in every row")
            self.assertGreater(float(rows[-1]["sim_s"]), 100.0, "2x real time for 72 s")
            self.assertGreaterEqual(sum(g["outcome"] == "reached" for g in goals), 1, goals)
            self.assertGreater(sum(int(r["mcl_count"]) for r in rows), 50)
            self.assertGreater(sum(int(r["ekf_count"]) for r in rows), 50)
            with open(os.path.join(out, "summary.md")) as f:
                summary = f.read()
            for line in ("| ran the hours asked | pass |", "| no crash | pass |",
                         "| no hang | pass |"):
                self.assertIn(line, summary)
            import rosbag
            with rosbag.Bag(os.path.join(out, "soak.bag")) as bag:
                topics = bag.get_type_and_topic_info().topics
                for topic in ("/scan", "/tf", "/tf_static", "/odom", "/ground_truth"):
                    self.assertIn(topic, topics)
                self.assertGreater(topics["/scan"].message_count, 500, "10 Hz for 100 s of sim")
                self.assertGreater(bag.get_end_time() - bag.get_start_time(), 100.0)

    def test_a_kill_ends_a_soak_early_and_judges_what_was_recorded(self):
        # A soak left running in the background (SIGINT ignored, as a shell's & leaves it),
        # then `kill`ed: the launch comes down and the run is judged, exit 1.
        with kept_dir() as out:
            p = subprocess.Popen(["/usr/bin/python3", SOAK, "--hours", "0.5", "--out", out,
                                  "--sample-period", "2"], stdout=subprocess.PIPE,
                                 stderr=subprocess.STDOUT, text=True,
                                 preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
            launch = "out:=" + out  # on the soak's roslaunch command line
            try:
                samples = os.path.join(out, "samples.csv")
                deadline = time.monotonic() + pace.wall(180)
                while time.monotonic() < deadline and p.poll() is None:
                    if os.path.exists(samples) and sum(1 for _ in open(samples)) >= 3:
                        break
                    time.sleep(0.5)
                self.assertIsNone(p.poll(), "the soak should still be running")
                p.send_signal(signal.SIGTERM)
                text, _ = p.communicate(timeout=pace.wall(120))
                self.assertEqual(p.returncode, 1, text)
                self.assertIn("interrupted; judging what was recorded", text)
                with open(os.path.join(out, "summary.md")) as f:
                    summary = f.read()
                self.assertIn("| ran the hours asked | **FAIL** |", summary)
                # the nodes the stop took down are not crashes
                self.assertIn("| no crash | pass |", summary)
                self.assertEqual(subprocess.run(["pgrep", "-f", launch], stdout=subprocess.PIPE,
                                                text=True).stdout.strip(), "",
                                 "the soak's launch was left behind")
            finally:
                # Whatever failed above, no stack is left running to load the tests after it.
                if p.poll() is None:
                    p.kill()
                    p.wait()
                subprocess.run(["pkill", "-INT", "-f", launch])

    def test_bad_arguments_exit_2_with_one_line(self):
        for args, words in ((["--hours", "0"], "--hours must be a positive"),
                            (["--world", "/nonexistent/w.yaml"], "no such world file"),
                            (["--out", "/proc/nope"], "cannot write there")):
            rc, _, err = soak(*args)
            self.assertEqual(rc, 2, err)
            lines = err.strip().splitlines()
            self.assertEqual(len(lines), 1, err)
            self.assertIn(words, lines[0])


if __name__ == "__main__":
    unittest.main()
