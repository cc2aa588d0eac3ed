"""The experiment runner without ROS: the seeded trial list, shards and merge, refusal of bad
input before anything is written; the metrics' definitions; the map reader."""
import contextlib
import io
import math
import os
import random
import tempfile
import unittest

import yaml

from whereami_tools import experiment, metrics, results
from whereami_tools.maps import GridMap

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
ARENA = os.path.join(ROOT, "worlds", "arena.yaml")
OFFICE = os.path.join(ROOT, "worlds", "office.yaml")


def config(argv):
    return experiment.build_config(experiment.parser().parse_args(argv))


def run_main(argv):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = experiment.main(argv)
    return rc, err.getvalue()


class TrialList(unittest.TestCase):
    def test_paper_scenario_is_the_same_route_for_both_robots(self):
        cfg, grid = config(["--world", ARENA, "--trials", "3"])
        trials = experiment.plan_trials(cfg, grid)
        self.assertEqual(len(trials), 6)
        self.assertEqual([t["robot"] for t in trials[:2]], ["benchmark", "alternative"])
        self.assertEqual({tuple(t["goal"]) for t in trials}, {(-5.0, -3.5, -math.pi / 2)})
        self.assertEqual(trials[0]["seed"], trials[1]["seed"])
        self.assertNotEqual(trials[0]["seed"], trials[2]["seed"])

    def test_random_pairs_are_seeded_free_reachable_and_apart(self):
        cfg, grid = config(["--world", ARENA, "--trials", "8", "--scenario", "random"])
        a = experiment.plan_trials(cfg, grid)
        b = experiment.plan_trials(cfg, grid)
        self.assertEqual(a, b)
        for t in a:
            s, g = t["start"], t["goal"]
            self.assertGreaterEqual(math.hypot(s[0] - g[0], s[1] - g[1]),
                                    experiment.RANDOM_MIN_DISTANCE)
            for p in (s, g):  # room to turn on the spot at both
                self.assertGreaterEqual(grid.clearance_at(p[0], p[1]),
                                        experiment.TURN_CLEARANCE)
            reach = grid.reachable(s[0], s[1], experiment.CLEARANCE)
            self.assertTrue(reach[grid.cell_of(g[0], g[1])])
        other, _ = config(["--world", ARENA, "--trials", "8", "--scenario", "random",
                           "--seed", "2"])
        self.assertNotEqual(experiment.plan_trials(other, grid)[0]["start"], a[0]["start"])

    def test_kidnap_targets_leave_room_to_turn(self):
        cfg, grid = config(["--world", ARENA, "--trials", "6", "--scenario", "kidnap"])
        for t in experiment.plan_trials(cfg, grid):
            to = t["kidnap"]["to"]
            self.assertGreaterEqual(grid.clearance_at(to[0], to[1]), experiment.TURN_CLEARANCE)

    def test_ports_held_by_running_trials_are_not_handed_out_again(self):
        held = [experiment.free_port() for _ in range(50)]
        try:
            self.assertEqual(len(set(held)), 50)
            self.assertTrue(all(20000 <= p < 32000 for p in held))
        finally:
            for p in held:
                experiment.release_port(p)
        self.assertFalse(set(held) & experiment._PORTS_HELD)

    def test_shards_partition_the_trial_list(self):
        cfg, grid = config(["--world", ARENA, "--trials", "7", "--scenario", "random"])
        whole = experiment.plan_trials(cfg, grid)
        parts = [experiment.shard_of(whole, (i, 3)) for i in (1, 2, 3)]
        merged = sorted((t for p in parts for t in p), key=lambda t: t["trial"])
        self.assertEqual(merged, whole)
        self.assertTrue(all(parts))

    def test_a_world_without_a_route_uses_its_spawn_and_the_farthest_reachable_cell(self):
        with tempfile.TemporaryDirectory() as d:
            world = os.path.join(d, "elsewhere.yaml")
            with open(world, "w") as f:
                f.write("map: %s\nspawn: [3.0, 10.75, 0.0]\n"
                        % os.path.join(ROOT, "maps", "office.yaml"))
            cfg, grid = config(["--world", world, "--trials", "1"])
        self.assertEqual(tuple(cfg["start"]), tuple(grid.spawn))
        goal = cfg["goal"]
        self.assertTrue(grid.reachable(cfg["start"][0], cfg["start"][1],
                                       experiment.CLEARANCE)[grid.cell_of(goal[0], goal[1])])
        self.assertGreater(math.hypot(goal[0] - cfg["start"][0], goal[1] - cfg["start"][1]), 8)

    def test_the_office_has_a_route_of_its_own(self):
        cfg, grid = config(["--world", OFFICE, "--trials", "1"])
        self.assertEqual(tuple(cfg["goal"]), experiment.PAPER_ROUTES["office"][1])


class BadInput(unittest.TestCase):
    def expect_refused(self, argv, words):
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "out")
            rc, err = run_main(argv + ["--out", out])
            self.assertEqual(rc, 2, err)
            self.assertIn(words, err)
            self.assertEqual(err.count("\n"), 1, "one line: " + err)
            self.assertFalse(os.path.exists(out), "something was written")

    def test_refusals(self):
        self.expect_refused(["--world", ARENA, "--trials", "0"], "--trials must be at least 1")
        self.expect_refused(["--world", "/nonexistent.yaml"], "no such file")
        self.expect_refused(["--world", ARENA, "--goal=-4.7,3.1,0"], "goal (-4.70, 3.10)")
        self.expect_refused(["--world", ARENA, "--start", "40,0,0"], "outside the map")
        self.expect_refused(["--world", ARENA, "--goal", "1,nan,0"], "three finite numbers")
        self.expect_refused(["--world", ARENA, "--shard", "4/3"], "--shard must be i/n")
        self.expect_refused(["--world", ARENA, "--localiser", "ekf", "--scenario", "global"],
                            "localise globally")
        with tempfile.TemporaryDirectory() as d:
            broken = os.path.join(d, "broken.yaml")
            with open(broken, "w") as f:
                f.write("image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
            self.expect_refused(["--world", broken], "missing.pgm")

    def test_unknown_robot_and_scenario_are_refused_by_the_parser(self):
        for argv in (["--robot", "tank"], ["--scenario", "dance"]):
            err = io.StringIO()
            with contextlib.redirect_stderr(err), self.assertRaises(SystemExit) as e:
                experiment.main(argv)
            self.assertEqual(e.exception.code, 2)
            self.assertIn("invalid choice", err.getvalue())

    def test_an_unwritable_out_is_refused(self):
        with tempfile.TemporaryDirectory() as d:
            blocker = os.path.join(d, "file")
            with open(blocker, "w"):
                pass
            rc, err = run_main(["--world", ARENA, "--out", os.path.join(blocker, "out")])
            self.assertEqual(rc, 2)
            self.assertIn("is not writable", err)


class Merge(unittest.TestCase):
    def shard(self, d, cfg, trials):
        os.makedirs(d)
        with open(os.path.join(d, "config.yaml"), "w") as f:
            yaml.safe_dump(cfg, f)
        rows = []
        for t in trials:
            row = {k: None for k in results.COLUMNS}
            row.update(trial=t, robot="benchmark", localiser="mcl", scenario="paper", seed=t,
                       outcome="reached", goal_time_s=30.0 + t, collisions=0, recoveries=0)
            rows.append(row)
        results.write_results(os.path.join(d, "results.csv"), rows)

    def test_merge_joins_shards_and_refuses_other_configurations(self):
        cfg, _ = config(["--world", ARENA, "--trials", "3", "--robot", "benchmark"])
        cfg = {k: v for k, v in cfg.items()}
        with tempfile.TemporaryDirectory() as d:
            dirs = [os.path.join(d, "s%d" % i) for i in (1, 2, 3)]
            for i, sd in enumerate(dirs):
                self.shard(sd, dict(cfg, shard="%d/3" % (i + 1)), [i + 1])
            out = os.path.join(d, "merged")
            rc, err = run_main(["merge"] + dirs + ["--out", out])
            self.assertEqual(rc, 0, err)
            self.assertEqual([r["trial"] for r in results.read_results(
                os.path.join(out, "results.csv"))], [1, 2, 3])
            self.assertTrue(os.path.isfile(os.path.join(out, "summary.md")))
            other = os.path.join(d, "other")
            self.shard(other, dict(cfg, seed=99), [4])
            rc, err = run_main(["merge", dirs[0], other, "--out", os.path.join(d, "m2")])
            self.assertEqual(rc, 2)
            self.assertIn("seed", err)
            rc, err = run_main(["merge", dirs[0], dirs[0], "--out", os.path.join(d, "m3")])
            self.assertEqual(rc, 2)
            self.assertIn("in two shards", err)


class Metrics(unittest.TestCase):
    def samples(self, errors, dt=0.1):
        return [(i * dt, (0.0, 0.0, 0.0), None if e is None else (e, 0.0, 0.0))
                for i, e in enumerate(errors)]

    def test_localise_time_needs_two_seconds_within_bounds(self):
        errs = [1.0] * 10 + [0.1] * 5 + [0.5] + [0.1] * 30
        self.assertAlmostEqual(metrics.localise_time(self.samples(errs)), 1.6)
        self.assertIsNone(metrics.localise_time(self.samples([0.1] * 20)))  # only 1.9 s
        self.assertAlmostEqual(metrics.localise_time(self.samples([0.1] * 21)), 0.0)
        self.assertIsNone(metrics.localise_time(self.samples([None] * 40)))

    def test_errors_and_path_length(self):
        rmse, mx = metrics.error_stats(self.samples([3.0, None, 4.0]))
        self.assertAlmostEqual(rmse, math.sqrt(12.5))
        self.assertEqual(mx, 4.0)
        self.assertEqual(metrics.final_errors(self.samples([1.0, 2.0, None])), (2.0, 0.0))
        poses = [(0.001 * (i % 2), 0.0) for i in range(100)] + [(3.0, 4.0)]
        self.assertAlmostEqual(metrics.path_length(poses), 5.0, places=2)

    def test_touches_and_stuck(self):
        touches = metrics.TouchCounter(debounce=1.0)
        for t, c in [(0, 0), (1, 1), (1.1, 0), (1.5, 1), (1.6, 0), (5, 1), (5.1, 0)]:
            touches.add(t, bool(c))
        self.assertEqual(touches.count, 2)
        watch = metrics.ProgressWatch(window=10.0, distance=0.25)
        self.assertFalse(any(watch.add(t, (0.01 * t, 0.0)) for t in range(10)))
        self.assertTrue(watch.add(10.5, (0.2, 0.0)))


class Maps(unittest.TestCase):
    def test_world_solids_are_drawn_and_clearance_is_near_euclidean(self):
        grid = GridMap.load(ARENA)
        self.assertLess(grid.clearance_at(-1.6, 1.3), 0.01)  # the low bench, not on the map
        self.assertGreater(grid.clearance_at(-0.5, -0.5), 0.5)
        d = grid.clearance_at(-5.0, 0.0)  # 1.0 m - 0.075 wall half width to the west wall
        self.assertAlmostEqual(d, 0.925, delta=0.06)
        rng = random.Random(3)
        s, g = grid.random_pair(rng, 0.35, 3.0)
        self.assertGreaterEqual(math.hypot(s[0] - g[0], s[1] - g[1]), 3.0)


if __name__ == "__main__":
    unittest.main()
