"""whereami_tools.soak's judge on made-up samples: a clean soak passes every target; a leak, a
crash, a restart, a stall, a goal never answered and a drifting localiser each fail theirs."""
import math
import os
import tempfile
import unittest

from whereami_tools import soak

NODES = ("world", "mcl")


def rows(hours=2.0, period=60.0, leak_mb_per_h=0.0, rmse=(0.03, 0.03), dead_after=None,
         restart_at=None, stall_at=None, seed_rss=20.0):
    out = []
    n = int(hours * 3600 / period) + 1
    for k in range(n):
        t = k * period
        err = rmse[0] if t < hours * 1800 else rmse[1]
        r = {"wall_s": "%.1f" % t, "sim_s": "%.1f" % (2 * t if stall_at is None or k < stall_at
                                                      else 2 * stall_at * period),
             "goals_ended": k // 3, "driving": "1", "mcl_updates": 10 * k,
             "mcl_sq_sum": "%.6f" % (20 * err * err), "mcl_count": 20,
             "ekf_sq_sum": "%.6f" % (20 * 0.01 ** 2), "ekf_count": 20}
        for i, name in enumerate(NODES):
            # a little noise that averages out, and the leak
            rss = seed_rss + i + 0.2 * math.sin(k * 1.7) + leak_mb_per_h * t / 3600.0
            pid = 100 + i
            if restart_at is not None and name == "mcl" and k >= restart_at:
                pid = 900
            if dead_after is not None and name == "mcl" and k > dead_after:
                pid, rss = 0, float("nan")
            r[name + "_pid"] = str(pid)
            r[name + "_rss_mb"] = "%.3f" % rss
            r[name + "_cpu_s"] = "%.2f" % (0.05 * t)
        out.append(r)
    return out


def verdicts_of(rs, goals=(), hours=2.0):
    _, v = soak.judge(rs, list(goals), [], hours, 600.0, nodes=NODES)
    return {name.split(" ")[0] + (" " + name.split(" ")[1] if name.startswith("no") else ""):
            passed for name, passed, _ in v}


class JudgeTest(unittest.TestCase):
    def test_a_clean_soak_passes_everything(self):
        out, v = soak.judge(rows(), [{"outcome": "reached"}] * 5, [], 2.0, 600.0, nodes=NODES)
        self.assertTrue(all(p for _, p, _ in v), v)
        self.assertAlmostEqual(out["nodes"]["world"]["cpu_share"], 0.05, places=6)
        self.assertAlmostEqual(out["mcl_rmse_first"], 0.03, places=6)
        self.assertLess(abs(out["nodes"]["mcl"]["rss_growth_mb_per_h"]), 0.2)
        self.assertEqual(out["goals_reached"], 5)

    def test_a_leak_of_two_mb_an_hour_fails_memory(self):
        v = verdicts_of(rows(leak_mb_per_h=2.0))
        self.assertFalse(v["RSS"])
        self.assertTrue(v["no crash"])

    def test_a_node_that_dies_or_restarts_is_a_crash(self):
        self.assertFalse(verdicts_of(rows(dead_after=30))["no crash"])
        self.assertFalse(verdicts_of(rows(restart_at=30))["no crash"])

    def test_nodes_taken_down_by_an_early_stop_are_not_a_crash(self):
        # the last sample of a stopped soak is taken while the launch takes the nodes down
        rs = rows(hours=1.0)
        for name in NODES:
            rs[-1][name + "_pid"], rs[-1][name + "_rss_mb"] = "0", "nan"
        events = ["wall 3600 s: mcl is gone (was pid 101)"]
        out, v = soak.judge(rs, [], events, 2.0, 600.0, nodes=NODES, interrupted=True)
        passed = {name: p for name, p, _ in v}
        self.assertTrue(passed["no crash"], v)
        self.assertFalse(passed["ran the hours asked"])
        self.assertEqual(out["events"], ["stopped early: world, mcl taken down by the stop"])
        # not stopped, the same samples are a crash; and a death before the stop still is one
        self.assertFalse(verdicts_of(rs)["no crash"])
        _, v = soak.judge(rows(hours=1.0, dead_after=30), [], [], 2.0, 600.0, nodes=NODES,
                          interrupted=True)
        self.assertFalse({name: p for name, p, _ in v}["no crash"])

    def test_sim_time_standing_still_is_a_hang(self):
        self.assertFalse(verdicts_of(rows(stall_at=50))["no hang"])

    def test_an_mcl_silent_while_driving_is_a_hang_only_when_it_lasts(self):
        # 2 s periods: 8 s of a robot turning on the spot until a recovery frees it is not a
        # hang; the MCL silent for 40 s while a goal is driven is.
        def silent(first, last):
            rs = rows(hours=0.1, period=2.0)
            for k in range(first, len(rs)):
                rs[k]["mcl_updates"] = str(10 * min(k, first) + 10 * max(0, k - last))
                rs[k]["goals_ended"] = "0"
            return rs
        self.assertTrue(verdicts_of(silent(40, 44), hours=0.1)["no hang"])
        self.assertFalse(verdicts_of(silent(40, 60), hours=0.1)["no hang"])
        _, v = soak.judge(silent(40, 60), [], [], 0.1, 600.0, nodes=NODES)
        self.assertIn("for 40 s (wall 80-120 s)", dict((n, w) for n, _, w in v)["no hang"])

    def test_a_goal_never_answered_is_a_hang(self):
        self.assertFalse(verdicts_of(rows(), goals=[{"outcome": "no answer"}])["no hang"])

    def test_a_localiser_that_drifts_fails_accuracy(self):
        self.assertFalse(verdicts_of(rows(rmse=(0.03, 0.08)))["MCL"])
        self.assertTrue(verdicts_of(rows(rmse=(0.03, 0.035)))["MCL"])

    def test_a_short_soak_is_not_a_full_one(self):
        v = verdicts_of(rows(hours=1.0), hours=2.0)
        self.assertFalse(v["ran"])

    def test_slope(self):
        self.assertAlmostEqual(soak.slope_per_hour([(0, 1.0), (1800, 2.0), (3600, 3.0)]), 2.0)
        self.assertIsNone(soak.slope_per_hour([(0, 1.0), (10, 2.0)]))

    def test_the_summary_is_written(self):
        out, v = soak.judge(rows(hours=0.5), [], ["mcl is gone"], 0.5, 300.0, nodes=NODES)
        path = os.path.join(tempfile.mkdtemp(), "summary.md")
        soak.write_summary(path, {"robot": "benchmark", "world_name": "office", "hours": 0.5,
                                  "real_time_factor": 2.0, "seed": 1}, out, v)
        with open(path) as f:
            text = f.read()
        self.assertIn("| no crash | pass |", text)
        self.assertIn("mcl is gone", text)

    def test_move_bases_heap_is_read_from_its_log(self):
        # The launch's output as roslaunch writes it: colour codes, stamps, other lines between.
        path = os.path.join(tempfile.mkdtemp(), "launch.log")
        with open(path, "w") as f:
            f.write("[ INFO] [1.0, 2.0]: move_base: goal reached (0.02 m off by the localiser)\n"
                    "\x1b[32m[DEBUG] [1797.5, 30.1]: move_base: heap after goal 1: 8.25 MB in "
                    "use, 11.50 MB held\x1b[0m\n"
                    "[ WARN] [1800.0, 31.0]: mcl: something else\n"
                    "[DEBUG] [1900.5, 60.2]: move_base: heap after goal 2: 9.75 MB in use, "
                    "12.00 MB held\n"
                    "[DEBUG] [2000.0, 90.0]: move_base: heap after goal 3: 8.50 MB in use, "
                    "12.25 MB held\n")
        heap = soak.read_heap(path)
        self.assertEqual(heap, [(1, 8.25, 11.5), (2, 9.75, 12.0), (3, 8.5, 12.25)])
        line = soak.heap_line(heap)
        for words in ("after goal 1 8.25 MB in use of 11.50 MB held", "after goal 3 8.50 MB of "
                      "12.25 MB", "the most in use 9.75 MB"):
            self.assertIn(words, line)
        self.assertIsNone(soak.heap_line(heap[:1]))
        self.assertEqual(soak.read_heap(path + ".missing"), [])

    def test_bad_arguments_are_refused(self):
        for argv in (["--hours", "0"], ["--hours", "nan"], ["--real-time-factor", "-1"]):
            with self.assertRaises(soak.SoakError):
                soak.parse_args(argv)


if __name__ == "__main__":
    unittest.main()
