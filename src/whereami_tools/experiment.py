"""The experiment runner (`scripts/whereami experiment`): N seeded trials per robot, each a
fresh stack (launch/trial.launch) on a ROS master port of its own, J at a time; one row per
trial in results.csv as soon as it ends (Ctrl-C keeps the finished ones), then the report.
`experiment merge DIR... --out DIR` joins shards of one configuration. docs/experiment.md."""
import argparse
import concurrent.futures
import json
import math
import os
import random
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

import yaml

from whereami_tools import pace
from whereami_tools import results as results_mod
from whereami_tools.maps import GridMap, MapError

ROBOTS = ("benchmark", "alternative")
SCENARIOS = ("paper", "tracking", "global", "kidnap", "random")
LOCALISERS = ("mcl", "ekf", "none")
# The paper's scenario in the arena: the same start and goal for both robots, the route from
# the north-east bay round the centre wall, past the low bench (which only the benchmark's
# laser sees) and behind the west wall to the paper's goal: ~15 m, the paper's minute.
# In the office: from its spawn at the west end of the main corridor, 13 m east along it and
# through the open-plan room's double door to a free spot beside its desks.
PAPER_ROUTES = {"arena": ((4.5, 3.3, math.pi), (-5.0, -3.5, -math.pi / 2)),
                "office": ((3.0, 10.75, 0.0), (16.5, 13.3, 0.0))}
CLEARANCE = 0.35      # m a start or goal must keep from any obstacle (both robots fit)
# m a random start, goal or kidnap target keeps: room for either robot to turn on the spot
# there (the alternative's chassis reaches 0.40 m behind its axle).
TURN_CLEARANCE = 0.5
RANDOM_MIN_DISTANCE = 3.0  # m between a random start and goal
# Keys of config.yaml that make two runs the same experiment (merge refuses others).
CONFIG_KEYS = ("robots", "localiser", "beside", "scenario", "trials", "seed", "world",
               "real_time_factor", "planner", "controller", "navigation", "extra_launch",
               "time_limit", "start", "goal")


class UsageError(Exception):
    """Bad input: one clear line, exit 2, nothing written."""


def _pose(text, what):
    try:
        v = [float(t) for t in text.split(",")]
    except ValueError:
        v = []
    if len(v) != 3 or not all(math.isfinite(t) for t in v):
        raise UsageError("%s must be x,y,yaw (three finite numbers), not '%s'" % (what, text))
    return tuple(v)


def _shard(text):
    m = re.fullmatch(r"(\d+)/(\d+)", text or "")
    if not m or not 1 <= int(m.group(1)) <= int(m.group(2)):
        raise UsageError("--shard must be i/n with 1 <= i <= n, not '%s'" % text)
    return int(m.group(1)), int(m.group(2))


def package_dir():
    here = os.path.dirname(os.path.abspath(__file__))
    for d in (os.path.join(here, "..", ".."),):  # the source tree: src/whereami_tools
        if os.path.isfile(os.path.join(d, "package.xml")):
            return os.path.abspath(d)
    out = subprocess.run(["rospack", "find", "whereami"], capture_output=True, text=True)
    return out.stdout.strip()


def farthest_goal(grid, start):
    """The reachable free cell farthest from `start` by path (BFS) distance: the `paper`
    scenario's goal in a world with no route of its own."""
    import collections
    region = grid.reachable(start[0], start[1], CLEARANCE)
    r0, c0 = grid.cell_of(start[0], start[1])
    dist = {(r0, c0): 0}
    queue = collections.deque([(r0, c0)])
    last = (r0, c0)
    while queue:
        r, c = last = queue.popleft()
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            n = (r + dr, c + dc)
            if 0 <= n[0] < grid.height and 0 <= n[1] < grid.width and region[n] \
                    and n not in dist:
                dist[n] = dist[(r, c)] + 1
                queue.append(n)
    x, y = grid.world_of(*last)
    return (x, y, math.atan2(y - start[1], x - start[0]))


def plan_trials(cfg, grid):
    """Every trial of the configuration, in order: (trial, robot, seed, start, goal, kidnap).
    Trial i has the same seed, start and goal for every robot."""
    rng = random.Random(cfg["seed"])
    trials = []
    for i in range(cfg["trials"]):
        seed = cfg["seed"] * 1000 + i + 1
        trial_rng = random.Random(rng.random())
        if cfg["scenario"] == "random":
            start, goal = grid.random_pair(trial_rng, CLEARANCE, RANDOM_MIN_DISTANCE,
                                           pose_clearance=TURN_CLEARANCE)
        else:
            start, goal = cfg["start"], cfg["goal"]
        kidnap = None
        if cfg["scenario"] == "kidnap":
            # teleported 4 m into the route, to a random reachable free pose 2 m or more away
            target, _ = grid.random_pair(trial_rng, CLEARANCE, 0.0, anchor=start,
                                         pose_clearance=TURN_CLEARANCE)
            kidnap = {"after_m": 4.0, "to": target}
        for robot in cfg["robots"]:
            trials.append({"trial": len(trials) + 1, "index": i, "robot": robot, "seed": seed,
                           "start": list(start), "goal": list(goal), "kidnap": kidnap})
    return trials


def shard_of(trials, shard):
    i, n = shard
    return [t for t in trials if (t["trial"] - 1) % n == i - 1]


_PORTS = random.Random()  # not the trials' seed: ports only need to differ between runs
_PORTS_HELD = set()       # ports given to trials still running in this process
_PORTS_LOCK = threading.Lock()


def free_port():
    """A free TCP port for a trial's master, below the kernel's ephemeral range (from 32768):
    a port the kernel handed out (bind to 0) can be handed again, to another trial's node,
    before roslaunch binds it, and roslaunch then takes that node for its master. A port is
    held until release_port(): two trials started at once never get the same one, although
    neither has bound it yet."""
    with _PORTS_LOCK:
        for _ in range(200):
            port = _PORTS.randrange(20000, 32000)
            if port in _PORTS_HELD:
                continue
            s = socket.socket()
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
            finally:
                s.close()
            _PORTS_HELD.add(port)
            return port
    raise RuntimeError("no free port for a ROS master in 20000-32000")


def release_port(port):
    with _PORTS_LOCK:
        _PORTS_HELD.discard(port)


def stop_launch(proc, grace):
    """Take down a roslaunch started in a session of its own: SIGINT (roslaunch stops its
    nodes), and SIGKILL to the whole group after `grace` s if it is still there."""
    if proc.poll() is not None:
        return
    os.killpg(proc.pid, signal.SIGINT)
    try:
        proc.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


# roslaunch found something other than a master on the port it was given
MASTER_CLASH = ("unknown method name", "is not a ROS master",
                "run_id on parameter server does not match declared run_id",
                "Unable to start XML-RPC server, port")


DIED = re.compile(r"\[([A-Za-z0-9_/]+)-\d+\] process has died \[pid \d+, exit code (-?\d+)")


class Runner:
    def __init__(self, cfg, out):
        self.cfg, self.out = cfg, out
        self.procs = {}
        self.lock = threading.Lock()
        self.stopping = False

    def launch_args(self, t, row_path, traj_path, record=True):
        c = self.cfg
        kid = t["kidnap"]
        args = ["robot:=%s" % t["robot"], "world:=%s" % c["world"],
                "x:=%r" % t["start"][0], "y:=%r" % t["start"][1], "yaw:=%r" % t["start"][2],
                "goal:=[%r, %r, %r]" % tuple(t["goal"]), "out:=%s" % row_path,
                "trajectory:=%s" % traj_path, "scenario:=%s" % c["scenario"],
                "localiser:=%s" % c["localiser"], "beside:=%s" % c["beside"],
                "navigation:=%s" % str(c["navigation"]).lower(), "planner:=%s" % c["planner"],
                "controller:=%s" % c["controller"], "seed:=%d" % t["seed"],
                "real_time_factor:=%r" % c["real_time_factor"],
                "time_limit:=%r" % c["time_limit"], "extra_launch:=%s" % c["extra_launch"]]
        if kid:
            args += ["kidnap_after:=%r" % kid["after_m"],
                     "kidnap_to:=[%r, %r, %r]" % tuple(kid["to"])]
        if record and c.get("bag"):
            os.makedirs(os.path.join(self.out, "bags"), exist_ok=True)
            args.append("bag:=%s" % os.path.join(self.out, "bags", "trial_%04d.bag" % t["trial"]))
        return args

    def run_one(self, t, screenshots=""):
        for _ in range(3):
            row = self._run_once(t, screenshots)
            if row is None or not row.pop("_retry", False):
                return row
        return row

    def _run_once(self, t, screenshots=""):
        name = ("showcase_%s" % t["robot"]) if screenshots else "trial_%04d" % t["trial"]
        work = tempfile.mkdtemp(prefix=name + "_", dir=os.path.join(self.out, ".work"))
        row_path = os.path.join(work, "row.json")
        traj_rel = os.path.join("trajectories", name + ".csv")
        log_path = os.path.join(self.out, "logs", name + ".log")
        port = free_port()
        env = dict(os.environ, ROS_MASTER_URI="http://127.0.0.1:%d" % port, ROS_IP="127.0.0.1",
                   ROS_HOME=work)
        env.pop("ROS_HOSTNAME", None)
        cmd = ["roslaunch", "-p", str(port), "--disable-title", self.cfg["trial_launch"]] + \
            self.launch_args(t, row_path, os.path.join(work, "trajectory.csv") if screenshots
                             else os.path.join(self.out, traj_rel), record=not screenshots)
        if screenshots:
            cmd.append("screenshots:=%s" % screenshots)
        wall_limit = pace.wall(
            self.cfg["time_limit"] / max(self.cfg["real_time_factor"], 0.5) * 2 + 180)
        wall0 = time.time()
        with open(log_path, "w") as log:
            proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env,
                                    start_new_session=True)
            with self.lock:
                self.procs[t["trial"]] = proc
            try:
                rc = proc.wait(timeout=wall_limit)
            except subprocess.TimeoutExpired:
                rc = None
                stop_launch(proc, 30)
            finally:
                with self.lock:
                    self.procs.pop(t["trial"], None)
                release_port(port)
        row = {}
        if os.path.isfile(row_path):
            with open(row_path) as f:
                row = json.load(f)
        with open(log_path, errors="replace") as f:
            log_text = f.read()
        died = [(m.group(1), int(m.group(2))) for m in DIED.finditer(log_text)
                if m.group(1) != "trial"]
        # A clash first: the nodes that met another trial's master die of it, and that is
        # the port's fault, not theirs.
        if not row and rc not in (None, 0) and any(m in log_text for m in MASTER_CLASH):
            row = {"_retry": True, "outcome": "crashed",
                   "reason": "roslaunch could not start a master on port %d (tried 3 ports)"
                   % port}
        elif died:
            row = dict(row, outcome="crashed",
                       reason="%s died (exit code %d)" % died[0] +
                       ("; the trial said: %s" % row["reason"] if row.get("reason") else ""))
        elif not row:
            tail = " | ".join(l for l in log_text.strip().splitlines()[-3:])
            row = {"outcome": "crashed",
                   "reason": ("the trial did not end within %.0f s of wall time" % wall_limit
                              if rc is None else "roslaunch exited %s with no result: %s"
                              % (rc, tail))}
        if self.stopping and row.get("outcome") == "crashed":
            return None  # interrupted by Ctrl-C: not a result
        c = self.cfg
        full = {k: None for k in results_mod.COLUMNS}
        full.update(trial=t["trial"], robot=t["robot"], localiser=c["localiser"],
                    scenario=c["scenario"], seed=t["seed"], world=c["world_name"],
                    planner=c["planner"], controller=c["controller"],
                    real_time_factor=c["real_time_factor"], beside=c["beside"],
                    start_x=t["start"][0], start_y=t["start"][1], start_yaw=t["start"][2],
                    goal_x=t["goal"][0], goal_y=t["goal"][1], goal_yaw=t["goal"][2])
        full.update({k: v for k, v in row.items() if k in full})
        if row.get("_retry"):
            full["_retry"] = True
        full["wall_time_s"] = time.time() - wall0
        full["trajectory"] = traj_rel if os.path.isfile(os.path.join(self.out, traj_rel)) \
            else None
        shutil.rmtree(work, ignore_errors=True)
        return full

    def showcase(self, trials):
        """rviz screenshots (start, mid-route, goal) of a rerun of each robot's first trial:
        a run of its own, so rviz's rendering never slows a scored trial. Returns the PNGs."""
        shots_dir = os.path.join(self.out, "screenshots")
        written = []
        for robot in self.cfg["robots"]:
            first = next((t for t in trials if t["robot"] == robot), None)
            if first is None or self.stopping:
                continue
            series = os.path.join(shots_dir, "." + robot)
            shutil.rmtree(series, ignore_errors=True)
            os.makedirs(series)
            print("experiment: rviz screenshots of %s (a rerun of trial %d)" % (robot,
                                                                               first["trial"]),
                  flush=True)
            self.run_one(first, screenshots=series)
            for name in ("start", "mid", "goal", "end"):
                src = os.path.join(series, name + ".png")
                if os.path.isfile(src):
                    dst = os.path.join(shots_dir, "%s_%s.png" % (robot, name))
                    os.replace(src, dst)
                    written.append(dst)
            shutil.rmtree(series, ignore_errors=True)
        if not written:
            print("experiment: warning: no rviz screenshot could be taken (logs/showcase_*.log)",
                  file=sys.stderr)
        return written

    def interrupt(self):
        self.stopping = True
        with self.lock:
            for proc in self.procs.values():
                try:
                    os.killpg(proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass


def terminal_bar(total, unit):
    """A tqdm progress bar when stderr is a terminal and tqdm is there; else None (the caller
    prints plain lines)."""
    if not sys.stderr.isatty():
        return None
    try:
        import tqdm
    except ImportError:
        return None
    return tqdm.tqdm(total=total, unit=unit, dynamic_ncols=True)


class Progress:
    def __init__(self, total):
        self.total, self.done, self.reached = total, 0, 0
        self.t0 = time.time()
        self.bar = terminal_bar(total, "trial")

    def update(self, row):
        self.done += 1
        self.reached += row["outcome"] == "reached"
        eta = (time.time() - self.t0) / self.done * (self.total - self.done)
        text = "trial %d %s: %s%s" % (row["trial"], row["robot"], row["outcome"],
                                       " (%s)" % row["reason"] if row.get("reason") else "")
        if self.bar is not None:
            self.bar.set_postfix_str("reached %d/%d" % (self.reached, self.done))
            self.bar.write(text)
            self.bar.update(1)
        else:
            print("experiment: [%d/%d, reached %d, ETA %.0f s] %s" %
                  (self.done, self.total, self.reached, eta, text), flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def build_config(a):
    if a.trials < 1:
        raise UsageError("--trials must be at least 1 (got %d)" % a.trials)
    if a.jobs < 1:
        raise UsageError("--jobs must be at least 1 (got %d)" % a.jobs)
    if not a.real_time_factor > 0:
        raise UsageError("--real-time-factor must be > 0 (got %g)" % a.real_time_factor)
    world = os.path.abspath(a.world)
    if not os.path.isfile(world):
        raise UsageError("--world %s: no such file" % a.world)
    try:
        grid = GridMap.load(world)
    except MapError as e:
        raise UsageError("--world: %s" % e)
    if a.extra_launch and not os.path.isfile(a.extra_launch):
        raise UsageError("--extra-launch %s: no such file" % a.extra_launch)
    beside = a.beside
    if beside == "auto":
        beside = {"mcl": "ekf", "ekf": "mcl"}.get(a.localiser, "")
    elif beside == "none":
        beside = ""
    if beside and (beside == a.localiser or a.localiser == "none"):
        raise UsageError("--beside %s needs --localiser the other one (mcl or ekf)" % beside)
    if a.scenario == "global" and a.localiser == "ekf":
        raise UsageError("--scenario global needs a localiser that can localise globally "
                         "(mcl): the EKF starts from a pose")
    world_name = os.path.splitext(os.path.basename(world))[0]
    start = _pose(a.start, "--start") if a.start else None
    goal = _pose(a.goal, "--goal") if a.goal else None
    if a.scenario != "random":
        route = PAPER_ROUTES.get(world_name)
        start = start or (route[0] if route else tuple(grid.spawn))
        goal = goal or (route[1] if route else farthest_goal(grid, start))
        for what, p in (("start", start), ("goal", goal)):
            if not grid.inside(p[0], p[1]):
                raise UsageError("the %s (%.2f, %.2f) is outside the map of %s"
                                 % (what, p[0], p[1], world))
            if grid.clearance_at(p[0], p[1]) < CLEARANCE:
                raise UsageError("the %s (%.2f, %.2f) is in or within %.2f m of a wall in %s"
                                 % (what, p[0], p[1], CLEARANCE, world))
        if not grid.reachable(start[0], start[1], CLEARANCE)[grid.cell_of(goal[0], goal[1])]:
            raise UsageError("the goal (%.2f, %.2f) cannot be reached from the start (%.2f, "
                             "%.2f) in %s" % (goal[0], goal[1], start[0], start[1], world))
    cfg = {"robots": list(ROBOTS) if a.robot == "both" else [a.robot],
           "localiser": a.localiser, "beside": beside, "scenario": a.scenario,
           "trials": a.trials, "seed": a.seed, "world": world, "world_name": world_name,
           "real_time_factor": a.real_time_factor, "planner": a.planner,
           "controller": a.controller, "navigation": a.navigation == "true",
           "extra_launch": os.path.abspath(a.extra_launch) if a.extra_launch else "",
           "time_limit": a.time_limit, "jobs": a.jobs,
           "start": list(start) if start else None, "goal": list(goal) if goal else None,
           "shard": a.shard or "1/1", "bag": a.bag,
           # by path: with a source and an install tree both on ROS_PACKAGE_PATH, roslaunch
           # refuses a file name it finds twice
           "trial_launch": os.path.join(package_dir(), "launch", "trial.launch")}
    return cfg, grid


def prepare_out(out, fresh):
    out = os.path.abspath(out)
    try:
        os.makedirs(out, exist_ok=True)
        probe = os.path.join(out, ".whereami-write-test")
        with open(probe, "w"):
            pass
        os.remove(probe)
    except OSError as e:
        raise UsageError("--out %s is not writable: %s" % (out, e.strerror or e))
    for sub in ("logs", "trajectories", ".work"):
        os.makedirs(os.path.join(out, sub), exist_ok=True)
    if fresh and os.path.exists(os.path.join(out, "results.csv")):
        os.remove(os.path.join(out, "results.csv"))
    return out


def run(a):
    cfg, grid = build_config(a)
    shard = _shard(a.shard) if a.shard else (1, 1)
    trials = shard_of(plan_trials(cfg, grid), shard)
    out = prepare_out(a.out, fresh=True)
    with open(os.path.join(out, "config.yaml"), "w") as f:
        yaml.safe_dump({k: cfg[k] for k in sorted(cfg)}, f, default_flow_style=None)
    csv_path = os.path.join(out, "results.csv")
    runner = Runner(cfg, out)
    progress = Progress(len(trials))
    rows = []
    print("experiment: %d trial(s) (%s, %s, %s, shard %s), %d at a time, %.1fx real time; "
          "results in %s" % (len(trials), "+".join(cfg["robots"]), cfg["localiser"],
                             cfg["scenario"], cfg["shard"], a.jobs, cfg["real_time_factor"], out),
          flush=True)
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=a.jobs)
    futures = [pool.submit(runner.run_one, t) for t in trials]
    interrupted = False
    try:
        for fut in concurrent.futures.as_completed(futures):
            row = fut.result()
            if row is None:
                continue
            results_mod.append_row(csv_path, row)
            rows.append(row)
            progress.update(row)
    except KeyboardInterrupt:
        interrupted = True
        print("\nexperiment: interrupted: stopping the running trials, keeping the %d finished"
              % len(rows), file=sys.stderr, flush=True)
        for f in futures:
            f.cancel()
        runner.interrupt()
    pool.shutdown(wait=True)
    progress.close()
    if a.screenshots and not interrupted:
        try:
            runner.showcase(trials)
        except KeyboardInterrupt:
            interrupted = True
            runner.interrupt()
    shutil.rmtree(os.path.join(out, ".work"), ignore_errors=True)
    rows.sort(key=lambda r: r["trial"])
    results_mod.write_results(csv_path, rows)
    finish(out, rows, cfg, grid_source=cfg["world"])
    return 130 if interrupted else 0


def finish(out, rows, cfg, grid_source):
    from whereami_tools import report
    summary = report.write_report(out, rows, cfg, map_yaml=grid_source)
    print(summary)
    print("experiment: results %s, report %s" % (os.path.join(out, "results.csv"),
                                                  os.path.join(out, "index.html")))


def merge(argv):
    ap = argparse.ArgumentParser(prog="whereami experiment merge",
                                 description="Join the shards of one experiment into one report.")
    ap.add_argument("dirs", nargs="+", metavar="DIR")
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    configs, rows = [], []
    for d in a.dirs:
        try:
            with open(os.path.join(d, "config.yaml")) as f:
                configs.append(yaml.safe_load(f))
            shard_rows = results_mod.read_results(os.path.join(d, "results.csv"))
        except (OSError, ValueError, yaml.YAMLError) as e:
            raise UsageError("merge: %s is not an experiment's output: %s" % (d, e))
        for r in shard_rows:
            r["trajectory"] = (os.path.relpath(os.path.join(os.path.abspath(d), r["trajectory"]),
                                               os.path.abspath(a.out))
                               if r.get("trajectory") else None)
        rows += shard_rows
    base = {k: configs[0].get(k) for k in CONFIG_KEYS}
    for d, c in zip(a.dirs[1:], configs[1:]):
        diff = [k for k in CONFIG_KEYS if c.get(k) != base[k]]
        if diff:
            raise UsageError("merge: %s is a different experiment from %s (%s differ)"
                             % (d, a.dirs[0], ", ".join(diff)))
    seen = {}
    for r in rows:
        if r["trial"] in seen:
            raise UsageError("merge: trial %d is in two shards" % r["trial"])
        seen[r["trial"]] = r
    out = prepare_out(a.out, fresh=False)
    shutil.rmtree(os.path.join(out, ".work"), ignore_errors=True)
    rows.sort(key=lambda r: r["trial"])
    results_mod.write_results(os.path.join(out, "results.csv"), rows)
    cfg = dict(configs[0], shard="merged from %d" % len(a.dirs))
    with open(os.path.join(out, "config.yaml"), "w") as f:
        yaml.safe_dump(cfg, f, default_flow_style=None)
    finish(out, rows, cfg, grid_source=cfg["world"])
    return 0


def parser():
    ap = argparse.ArgumentParser(prog="whereami experiment",
                                 description="The paper's experiment, repeatable at scale: "
                                             "seeded trials, one row each, and a report.")
    ap.add_argument("--robot", choices=ROBOTS + ("both",), default="both")
    ap.add_argument("--localiser", choices=LOCALISERS, default="mcl")
    ap.add_argument("--beside", choices=("auto", "none", "mcl", "ekf"), default="auto",
                    help="a second localiser on the same trial (auto: the other one)")
    ap.add_argument("--scenario", choices=SCENARIOS, default="paper")
    ap.add_argument("--trials", type=int, default=10, help="trials per robot")
    ap.add_argument("--jobs", type=int, default=2, help="trials run at once")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--world", default=None, help="a world YAML or a plain map_server YAML")
    ap.add_argument("--out", default="out/experiment")
    ap.add_argument("--real-time-factor", type=float, default=2.0)
    ap.add_argument("--planner", choices=("astar", "ompl"), default="astar")
    ap.add_argument("--controller", choices=("dwa", "rpp"), default="dwa")
    ap.add_argument("--navigation", choices=("true", "false"), default="true")
    ap.add_argument("--extra-launch", default="", metavar="FILE",
                    help="a launch file of your own nodes, started beside each trial")
    ap.add_argument("--start", help="x,y,yaw (default: the scenario's)")
    ap.add_argument("--goal", help="x,y,yaw (default: the scenario's)")
    ap.add_argument("--time-limit", type=float, default=300.0, help="s of sim time per goal")
    ap.add_argument("--shard", default=None, metavar="i/n")
    ap.add_argument("--no-screenshots", dest="screenshots", action="store_false")
    ap.add_argument("--bag", action="store_true",
                    help="record one rosbag per trial (every topic but the camera's) in DIR/bags")
    return ap


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    try:
        if argv[:1] == ["merge"]:
            return merge(argv[1:])
        a = parser().parse_args(argv)
        if a.world is None:
            a.world = os.path.join(package_dir(), "worlds", "arena.yaml")
        if a.shard:
            _shard(a.shard)
        return run(a)
    except UsageError as e:
        print("whereami experiment: error: %s" % e, file=sys.stderr)
        return 2
