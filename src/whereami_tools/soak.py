"""The soak (`scripts/whereami soak`): the world, the MCL with the EKF beside it and the
navigation node driving to random reachable goals for H hours of wall time, watched by the soak
node (whereami_tools.soak_watch, started by launch/soak.launch). This module is the runner and
the judge, and needs no ROS: it starts the launch on a master of its own, and when the launch
ends (the watch node's hours are up, or Ctrl-C) it reads what the watch wrote and writes
summary.md, judged against the targets (docs/soak.md):

- no crash: every watched node alive to the end, with the pid it started with;
- no hang: simulated time and the MCL's updates moved on in every sample period, and every goal
  ended (reached or aborted with a reason) within its limit;
- memory: each node's resident set grows by at most 1 MB per hour after the warm-up (the slope
  of a least-squares line through its samples);
- accuracy: the MCL's position RMSE over the last hour (or the last half, in a shorter soak) at
  most 1.1 x that of the first plus 1 cm.

Files in --out: samples.csv (one row per sample period: time, goals, errors, and each node's
RSS, CPU seconds and pid), goals.csv (one row per goal), events.log (what the watch saw go
wrong), summary.md, and launch.log."""
import argparse
import csv
import math
import os
import re
import signal
import subprocess
import sys

RSS_GROWTH_LIMIT_MB_PER_H = 1.0
RMSE_RATIO_LIMIT = 1.1
RMSE_SLACK_M = 0.01
WATCHED = ("world", "mcl", "ekf", "move_base", "map_server", "robot_state_publisher")


class SoakError(Exception):
    """Bad input, or a soak that could not run: one line for the user."""


# -- the judge (pure functions on the watch's rows) ----------------------------------------------
def slope_per_hour(points):
    """Least-squares slope of (t_s, value) points, per hour; None for fewer than 3 points or
    no spread in time."""
    if len(points) < 3:
        return None
    n = float(len(points))
    mt = sum(t for t, _ in points) / n
    mv = sum(v for _, v in points) / n
    stt = sum((t - mt) ** 2 for t, _ in points)
    if stt <= 0.0:
        return None
    stv = sum((t - mt) * (v - mv) for t, v in points)
    return stv / stt * 3600.0


def rmse_of(sq_sum, count):
    return math.sqrt(sq_sum / count) if count else None


def window_rmse(rows, key, lo_s, hi_s):
    """RMSE of `key` (mcl or ekf) over the sample rows whose wall time lies in [lo_s, hi_s):
    each row holds the sum of squared errors and the count over its period."""
    sq = sum(float(r[key + "_sq_sum"]) for r in rows if lo_s <= float(r["wall_s"]) < hi_s)
    n = sum(int(r[key + "_count"]) for r in rows if lo_s <= float(r["wall_s"]) < hi_s)
    return rmse_of(sq, n)


# Wall s the MCL may go without an update while a goal is driven: longer than the navigation's
# progress check (10 s of sim time) and its first recovery take at 2x real time.
MCL_STALL_S = 30.0


def judge(rows, goals, events, hours, warmup_s, nodes=WATCHED, interrupted=False):
    """The summary of a soak: a dict of figures and a list of (target, passed, what) lines.
    interrupted: the soak was stopped early (Ctrl-C, a kill). Its last sample is then taken
    while the launch takes the nodes down, so a node missing from it only is not a crash."""
    out = {"rows": len(rows), "goals": len(goals), "events": list(events),
           "interrupted": interrupted}
    verdicts = []
    if not rows:
        verdicts.append(("the soak ran", False, "no sample was written"))
        return out, verdicts
    wall_end = float(rows[-1]["wall_s"])
    out["wall_h"] = wall_end / 3600.0
    out["sim_h"] = float(rows[-1]["sim_s"]) / 3600.0
    out["ran_full"] = wall_end >= hours * 3600.0 * 0.98
    verdicts.append(("ran the hours asked", out["ran_full"],
                     "%.2f h of %.2f h%s" % (wall_end / 3600.0, hours,
                                            ", stopped early" if interrupted else "")))
    # crashes: alive to the end with the first pid (to the sample before the stop, when stopped)
    alive_rows = rows[:-1] if interrupted and len(rows) > 1 else rows
    per_node = {}
    crashed = []
    taken_down = []
    for name in nodes:
        pids = [r.get(name + "_pid", "") for r in alive_rows]
        seen = [p for p in pids if p not in ("", "0")]
        alive_end = pids[-1] not in ("", "0")
        restarts = sum(1 for a, b in zip(seen, seen[1:]) if a != b)
        rss = [(float(r["wall_s"]), float(r[name + "_rss_mb"])) for r in rows
               if r.get(name + "_rss_mb", "") not in ("", "nan")]
        cpu = [(float(r["wall_s"]), float(r[name + "_cpu_s"])) for r in rows
               if r.get(name + "_cpu_s", "") not in ("", "nan")]
        after = [p for p in rss if p[0] >= warmup_s]
        growth = slope_per_hour(after)
        cpu_share = None
        if len(cpu) >= 2 and cpu[-1][0] > cpu[0][0]:
            cpu_share = (cpu[-1][1] - cpu[0][1]) / (cpu[-1][0] - cpu[0][0])
        per_node[name] = {
            "alive_at_end": alive_end, "restarts": restarts,
            "rss_start_mb": rss[0][1] if rss else None, "rss_end_mb": rss[-1][1] if rss else None,
            "rss_max_mb": max(v for _, v in rss) if rss else None,
            "rss_growth_mb_per_h": growth, "cpu_share": cpu_share}
        if not alive_end or restarts:
            crashed.append(name)
        elif rows[-1].get(name + "_pid", "") in ("", "0"):
            taken_down.append(name)
    out["nodes"] = per_node
    if interrupted and taken_down:
        # the stop's own "is gone" lines are not news
        gone = tuple("%s is gone" % n for n in taken_down)
        out["events"] = [e for e in out["events"] if not any(g in e for g in gone)] + \
            ["stopped early: %s taken down by the stop" % ", ".join(taken_down)]
    verdicts.append(("no crash", not crashed,
                     ("every node alive to the end, never restarted" if not interrupted else
                      "every node alive until the stop, never restarted") if not crashed
                     else "died or restarted: " + ", ".join(crashed)))
    # hangs: sim time moving in every period; the MCL updating while a goal is driven (a robot
    # that stands still while driving, turning on the spot until the progress check's recovery
    # frees it, gives the MCL nothing to update on: only a silence longer than MCL_STALL_S of
    # wall time counts); every goal ended
    stalls = []
    quiet_from = quiet_to = None

    def end_quiet():
        if quiet_from is not None and quiet_to - quiet_from >= MCL_STALL_S:
            stalls.append("the MCL did not update while driving for %.0f s (wall %.0f-%.0f s)"
                          % (quiet_to - quiet_from, quiet_from, quiet_to))

    for a, b in zip(rows, rows[1:]):
        quiet = False
        if float(b["sim_s"]) <= float(a["sim_s"]):
            stalls.append("sim time stood at %.1f s (wall %.0f-%.0f s)"
                          % (float(a["sim_s"]), float(a["wall_s"]), float(b["wall_s"])))
        else:
            quiet = int(b.get("mcl_updates", 0) or 0) <= int(a.get("mcl_updates", 0) or 0) and \
                int(b.get("goals_ended", 0) or 0) == int(a.get("goals_ended", 0) or 0) and \
                b.get("driving", "0") == "1" and a.get("driving", "0") == "1"
        if quiet:
            if quiet_from is None:
                quiet_from = float(a["wall_s"])
            quiet_to = float(b["wall_s"])
        else:
            end_quiet()
            quiet_from = None
    end_quiet()
    hung_goals = [g for g in goals if g.get("outcome") == "no answer"]
    out["stalls"] = stalls
    verdicts.append(("no hang", not stalls and not hung_goals,
                     "sim time and the MCL moved on in every period; every goal ended"
                     if not stalls and not hung_goals else
                     "; ".join(stalls[:3] + ["%d goal(s) never answered" % len(hung_goals)]
                               if hung_goals else stalls[:3])))
    # memory
    growing = []
    for name, s in per_node.items():
        g = s["rss_growth_mb_per_h"]
        if g is not None and g > RSS_GROWTH_LIMIT_MB_PER_H:
            growing.append("%s %+.2f MB/h" % (name, g))
    measured = [n for n, s in per_node.items() if s["rss_growth_mb_per_h"] is not None]
    if not measured:
        what = "too few samples after the warm-up"
    elif growing:
        what = "growing: " + ", ".join(growing)
    else:
        worst = max(measured, key=lambda n: per_node[n]["rss_growth_mb_per_h"])
        what = "worst %s %+.2f MB/h" % (worst, per_node[worst]["rss_growth_mb_per_h"])
    verdicts.append(("RSS growth <= %.0f MB/h per node after the warm-up"
                     % RSS_GROWTH_LIMIT_MB_PER_H, bool(measured) and not growing, what))
    # accuracy: first vs last window
    span = min(3600.0, wall_end / 2.0)
    first = window_rmse(rows, "mcl", 0.0, span)
    last = window_rmse(rows, "mcl", wall_end - span, wall_end + 1.0)
    out["mcl_rmse_first"], out["mcl_rmse_last"] = first, last
    out["mcl_rmse_all"] = window_rmse(rows, "mcl", 0.0, wall_end + 1.0)
    out["ekf_rmse_all"] = window_rmse(rows, "ekf", 0.0, wall_end + 1.0)
    out["window_h"] = span / 3600.0
    ok = first is not None and last is not None and \
        last <= RMSE_RATIO_LIMIT * first + RMSE_SLACK_M
    verdicts.append(("MCL RMSE no worse at the end",
                     ok, "first %.2f h %s, last %s" % (span / 3600.0, fmt_m(first), fmt_m(last))))
    reached = sum(1 for g in goals if g.get("outcome") == "reached")
    out["goals_reached"] = reached
    return out, verdicts


def fmt_m(v):
    return "—" if v is None else "%.3f m" % v


def fmt(v, f="%.2f"):
    return "—" if v is None else f % v


def write_summary(path, cfg, out, verdicts):
    lines = ["# whereami soak", "",
             "**robot** %s · **world** %s · **hours** %s · **real_time_factor** %s · **seed** %s"
             % (cfg["robot"], cfg["world_name"], cfg["hours"], cfg["real_time_factor"],
                cfg["seed"]), "",
             "%.2f h of wall time, %.2f h simulated; %d goal(s) sent, %d reached."
             % (out.get("wall_h", 0.0), out.get("sim_h", 0.0), out["goals"],
                out.get("goals_reached", 0)), "",
             "## Targets", "", "| target | result | |", "|---|---|---|"]
    for name, passed, what in verdicts:
        lines.append("| %s | %s | %s |" % (name, "pass" if passed else "**FAIL**", what))
    if "nodes" in out:
        lines += ["", "## Nodes", "",
                  "| node | RSS start (MB) | end | max | growth after warm-up (MB/h) | CPU "
                  "(share of a core) | restarts | alive at end |", "|---|---|---|---|---|---|---|---|"]
        for name, s in out["nodes"].items():
            lines.append("| %s | %s | %s | %s | %s | %s | %d | %s |"
                         % (name, fmt(s["rss_start_mb"], "%.1f"), fmt(s["rss_end_mb"], "%.1f"),
                            fmt(s["rss_max_mb"], "%.1f"), fmt(s["rss_growth_mb_per_h"], "%+.3f"),
                            fmt(s["cpu_share"], "%.3f"), s["restarts"],
                            "yes" if s["alive_at_end"] else "**no**"))
        lines += ["", "## Localisation", "",
                  "MCL position RMSE over the whole run %s (first %.2f h %s, last %s); the EKF "
                  "beside it %s." % (fmt_m(out.get("mcl_rmse_all")), out.get("window_h", 0.0),
                                     fmt_m(out.get("mcl_rmse_first")),
                                     fmt_m(out.get("mcl_rmse_last")),
                                     fmt_m(out.get("ekf_rmse_all")))]
    if out.get("heap"):
        lines += ["", "## move_base's heap", "", out["heap"]]
    if out["events"]:
        lines += ["", "## Events", ""] + ["- " + e for e in out["events"][:50]]
    lines += ["", "Files: samples.csv (every sample period), goals.csv, events.log, launch.log "
              "(docs/soak.md)."]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


HEAP_LINE = re.compile(r"heap after goal (\d+): ([0-9.]+) MB in use, ([0-9.]+) MB held")


def read_heap(path):
    """move_base's heap after each goal, from its own log in the launch's output: a list of
    (goal, MB in use, MB held). In use growing is a leak; only held growing, fragmentation."""
    if not os.path.exists(path):
        return []
    with open(path, errors="replace") as f:
        return [(int(m.group(1)), float(m.group(2)), float(m.group(3)))
                for m in (HEAP_LINE.search(line) for line in f) if m]


def heap_line(heap):
    """One line of the summary on move_base's heap, or None without figures."""
    if len(heap) < 2:
        return None
    (g0, use0, held0), (g1, use1, held1) = heap[0], heap[-1]
    peak = max(h[1] for h in heap)
    return ("move_base's heap (its own log, after each goal, free pages handed back): after "
            "goal %d %.2f MB in use of %.2f MB held; after goal %d %.2f MB of %.2f MB; the most "
            "in use %.2f MB." % (g0, use0, held0, g1, use1, held1, peak))


def read_csv(path):
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def read_events(path):
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return [line.rstrip("\n") for line in f if line.strip()]


# -- the runner ------------------------------------------------------------------------------
def parse_args(argv):
    ap = argparse.ArgumentParser(prog="scripts/whereami soak", description=(
        "The world, the MCL with the EKF beside it and navigation to random goals for H hours; "
        "RSS, CPU, errors and goals over time, judged against the soak's targets."))
    ap.add_argument("--hours", type=float, default=2.0, help="wall-clock hours (default 2)")
    ap.add_argument("--robot", default="benchmark", choices=("benchmark", "alternative"))
    ap.add_argument("--world", default=None, help="a world YAML (default: the office)")
    ap.add_argument("--real-time-factor", type=float, default=2.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--sample-period", type=float, default=None,
                    help="wall s between samples (default: 60, or hours x 60 s when shorter)")
    ap.add_argument("--warmup-minutes", type=float, default=None,
                    help="RSS growth is judged after this (default: 10, or a sixth of the run)")
    ap.add_argument("--out", default=None, help="folder for the results (default ./out/soak)")
    ap.add_argument("--bag", action="store_true",
                    help="also record OUT/soak.bag: the laser, tf, odometry and ground truth "
                         "(what `replay` plays into a localiser)")
    a = ap.parse_args(argv)
    if not (a.hours > 0.0 and math.isfinite(a.hours)):
        raise SoakError("--hours must be a positive number of hours")
    if not (a.real_time_factor > 0.0 and math.isfinite(a.real_time_factor)):
        raise SoakError("--real-time-factor must be positive")
    return a


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv=None, root=None):
    try:
        from whereami_tools.experiment import package_dir
        root = root or package_dir()
        a = parse_args(sys.argv[1:] if argv is None else argv)
        world = os.path.abspath(a.world or os.path.join(root, "worlds", "office.yaml"))
        if not os.path.isfile(world):
            raise SoakError("%s: no such world file" % world)
        out = os.path.abspath(a.out or os.path.join(os.getcwd(), "out", "soak"))
        try:
            os.makedirs(out, exist_ok=True)
            probe = os.path.join(out, ".write-test")
            open(probe, "w").close()
            os.remove(probe)
        except OSError as e:
            raise SoakError("%s: cannot write there (%s)" % (out, e.strerror or e))
        for name in ("samples.csv", "goals.csv", "events.log", "summary.md", "soak.bag"):
            if os.path.exists(os.path.join(out, name)):
                os.remove(os.path.join(out, name))
        period = a.sample_period or min(60.0, max(2.0, a.hours * 60.0))
        warmup = 60.0 * (a.warmup_minutes if a.warmup_minutes is not None
                         else min(10.0, a.hours * 60.0 / 6.0))
        cfg = {"robot": a.robot, "world": world,
               "world_name": os.path.splitext(os.path.basename(world))[0], "hours": a.hours,
               "real_time_factor": a.real_time_factor, "seed": a.seed}
        from whereami_tools.experiment import free_port, release_port, stop_launch
        port = free_port()
        env = dict(os.environ, ROS_MASTER_URI="http://127.0.0.1:%d" % port, ROS_IP="127.0.0.1")
        env.pop("ROS_HOSTNAME", None)
        # By its path: a workspace can hold the package more than once (an install and a
        # sanitized install beside the source), and roslaunch refuses to choose.
        cmd = ["roslaunch", "-p", str(port), "--disable-title",
               os.path.join(root, "launch", "soak.launch"),
               "robot:=%s" % a.robot, "world:=%s" % world, "hours:=%r" % a.hours,
               "real_time_factor:=%r" % a.real_time_factor, "seed:=%d" % a.seed,
               "out:=%s" % out, "sample_period:=%r" % period]
        if a.bag:
            cmd.append("bag:=%s" % os.path.join(out, "soak.bag"))
        print("soak: %s robot in the %s, %.2f h at %.1fx real time, sampled every %.0f s; "
              "results in %s" % (a.robot, cfg["world_name"], a.hours, a.real_time_factor, period,
                                 out), flush=True)
        interrupted = False
        # Ctrl-C, and a `kill` (SIGTERM) of a soak left running in the background (where the
        # shell has SIGINT ignored), end it early and judge what was recorded.
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, _interrupt)
        with open(os.path.join(out, "launch.log"), "w") as log:
            proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env,
                                    start_new_session=True)
            try:
                # the watch node ends the launch; a margin for start-up and shut-down
                proc.wait(timeout=a.hours * 3600.0 + 600.0)
            except KeyboardInterrupt:
                interrupted = True
                print("soak: interrupted; judging what was recorded", flush=True)
            except subprocess.TimeoutExpired:
                pass
            finally:
                stop_launch(proc, 60)
                release_port(port)
        rows = read_csv(os.path.join(out, "samples.csv"))
        goals = read_csv(os.path.join(out, "goals.csv"))
        events = read_events(os.path.join(out, "events.log"))
        summary, verdicts = judge(rows, goals, events, a.hours, warmup,
                                  interrupted=interrupted)
        summary["heap"] = heap_line(read_heap(os.path.join(out, "launch.log")))
        write_summary(os.path.join(out, "summary.md"), cfg, summary, verdicts)
        with open(os.path.join(out, "summary.md")) as f:
            print(f.read(), end="")
        failed = [v for v in verdicts if not v[1]]
        print("soak: %s; %s" % ("every target met" if not failed else
                                "%d target(s) missed" % len(failed),
                                os.path.join(out, "summary.md")), flush=True)
        return 1 if failed or interrupted else 0
    except SoakError as e:
        print("soak: error: %s" % e, file=sys.stderr)
        return 2
