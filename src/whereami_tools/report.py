"""The experiment report: summary.md, plots and index.html in the output directory.

It lays our trials out as the paper's Table 4 ("Where Am I", section 4), sets the paper's
own numbers beside ours, and answers the paper's open questions - does one robot get stuck
more often, does one reach the goal faster, do they localise equally fast - with Fisher's
exact test and the Mann-Whitney U test (stats.py), success rates with 95 % Wilson intervals.
ROS-free: it reads only the rows (results.py), their trajectory CSVs and a map_server YAML.
"""
import argparse
import glob
import html
import itertools
import math
import os
import re
import sys
import warnings

from whereami_tools import results as results_table
from whereami_tools import stats

# Table 4 of the paper, one entry per trial: (localisation s, goal s), or None where the
# paper printed "stuck". The paper prints goal times as minutes.seconds ("1.36"); its text
# gives the benchmark's average as "1 minute and 36 seconds", so 1.36 is 96 s.
PAPER_TABLE4 = {
    "benchmark": ((0.48, 96.0), (0.47, 96.0), None, (0.52, 97.0), None),
    "alternative": (None, None, None, (0.39, 81.0), (0.36, 81.0)),
}
PAPER_LOCALISER = "amcl"
PAPER_STUCK_OUTCOME = "stuck"
SIGNIFICANCE_LEVEL = 0.05
TABLE4_MAX_TRIALS = 50
NOT_REACHED_MAX_LISTED = 40
PLOT_DPI = 100
CONFIG_HEADER_KEYS = ("robots", "localiser", "beside", "scenario", "trials", "seed", "world",
                      "real_time_factor", "planner", "controller")
DASH = "\u2014"
PLUS_MINUS = "\u00b1"
IMAGE_CAPTIONS = {
    "trajectories.png": "True (solid) and estimated (dashed) paths of every trial; "
                        "circles: starts, stars: goals.",
    "error_vs_time.png": "Position error of the estimate against time, one line per trial.",
    "error_cdf.png": "Distribution of the position error over all samples.",
    "goal_time.png": "Time to goal of the trials that reached it; diamonds: the paper's trials.",
}


def paper_rows():
    """The paper's Table 4 as result rows (outcome, localise_time_s, goal_time_s)."""
    rows = []
    for robot, trials in PAPER_TABLE4.items():
        for trial, times in enumerate(trials, 1):
            localise, goal = times if times is not None else (None, None)
            rows.append(dict(trial=trial, robot=robot, localiser=PAPER_LOCALISER,
                             outcome="reached" if times is not None else PAPER_STUCK_OUTCOME,
                             localise_time_s=localise, goal_time_s=goal))
    return rows


# ----------------------------------------------------------------------------- helpers

def _number(value):
    """value as a float, or None when missing, not a number or nan."""
    if value is None or value == "":
        return None
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return None if math.isnan(value) else value


def _values(rows, column):
    return [v for v in (_number(row.get(column)) for row in rows) if v is not None]


def _reached(rows):
    return [row for row in rows if row.get("outcome") == "reached"]


def _fmt(value, decimals):
    value = _number(value)
    return DASH if value is None else "%.*f" % (decimals, value)


def _fmt_spread(values, decimals):
    """'mean ± sd (median)' of values, or a dash when there are none."""
    summary = stats.describe(values)
    if summary["n"] == 0:
        return DASH
    if summary["n"] == 1:
        return "%.*f" % (decimals, summary["mean"])
    return "%.*f %s %.*f (%.*f)" % (decimals, summary["mean"], PLUS_MINUS, decimals,
                                    summary["sd"], decimals, summary["median"])


def _fmt_p(p):
    if p is None or math.isnan(p):
        return DASH
    if p < 0.001:
        return "< 0.001"
    return "%.3f" % p if p < 0.1 else "%.2f" % p


def _p_clause(p):
    text = _fmt_p(p)
    return "p " + text if text.startswith("<") else "p = " + text


def _fmt_rate(successes, n):
    if n == 0:
        return DASH
    lo, hi = stats.wilson_interval(successes, n)
    return "%.0f %% [%.0f, %.0f]" % (100.0 * successes / n, 100.0 * lo, 100.0 * hi)


def _title(name):
    return name[:1].upper() + name[1:]


def _table(header, body):
    def line(cells):
        return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"
    return [line(header), "|" + "|".join("---" for _ in header) + "|"] + [line(r) for r in body]


def _robot_names(config):
    robots = (config or {}).get("robots")
    if isinstance(robots, str):
        return [r.strip() for r in robots.replace(",", " ").split() if r.strip()]
    if isinstance(robots, dict):
        return [str(name) for name in robots]
    if isinstance(robots, (list, tuple)):
        names = []
        for robot in robots:
            names.append(str(robot.get("name")) if isinstance(robot, dict) else str(robot))
        return names
    return []


class _Arm:
    """The trials of one (robot, localiser) pair."""

    def __init__(self, robot, localiser, rows, label):
        self.robot, self.localiser, self.rows, self.label = robot, localiser, rows, label

    @property
    def reached(self):
        return _reached(self.rows)

    @property
    def not_reached(self):
        return [row for row in self.rows if row.get("outcome") != "reached"]


def _arms(rows, config):
    """(robot, localiser) groups, robots in the config's order then in order of appearance."""
    order = _robot_names(config)
    keys = []
    for row in rows:
        key = (str(row.get("robot") or "?"), str(row.get("localiser") or "?"))
        if key not in keys:
            keys.append(key)
    robot_rank = {name: i for i, name in enumerate(order)}
    first_seen = {}
    for robot, _ in keys:
        first_seen.setdefault(robot, len(first_seen))
    keys.sort(key=lambda k: (robot_rank.get(k[0], len(order)), first_seen[k[0]]))
    several_localisers = len({localiser for _, localiser in keys}) > 1
    arms = []
    for robot, localiser in keys:
        members = [row for row in rows if (str(row.get("robot") or "?"),
                                           str(row.get("localiser") or "?")) == (robot, localiser)]
        label = "%s/%s" % (robot, localiser) if several_localisers else robot
        arms.append(_Arm(robot, localiser, members, label))
    return arms


def _trial_key(row):
    trial = row.get("trial")
    return (trial is None, trial if trial is not None else 0)


# ----------------------------------------------------------------------------- sections

def _config_header(config, rows):
    config = config or {}
    parts = []
    keys = [k for k in CONFIG_HEADER_KEYS if k in config]
    keys += sorted(k for k in config if k not in CONFIG_HEADER_KEYS)
    for key in keys:
        value = config[key]
        if value is None or value == "" or value == []:
            continue
        if isinstance(value, (list, tuple)):
            value = ", ".join(str(v) for v in value)
        elif isinstance(value, dict):
            value = ", ".join("%s=%s" % item for item in value.items())
        elif isinstance(value, str) and os.path.isabs(value):
            value = os.path.basename(value)
        parts.append("**%s** %s" % (key, value))
    lines = ["# whereami experiment: the paper's Table 4, reproduced", ""]
    if parts:
        lines += [" \u00b7 ".join(parts), ""]
    lines += ["%d trial(s) recorded in results.csv. Times are simulated seconds." % len(rows), ""]
    return lines


def _table4_cells(row):
    if row is None:
        return ["", ""]
    outcome = row.get("outcome") or "?"
    localise = _number(row.get("localise_time_s"))
    if outcome == "reached":
        return [_fmt(localise, 2), _fmt(row.get("goal_time_s"), 1)]
    return [outcome if localise is None else "%.2f" % localise, outcome]


def _table4_lines(arms, arm_titles, rows_by_arm_and_trial, trials):
    header = ["Trial"]
    for title in arm_titles:
        header += ["%s: localisation (s)" % title, "goal (s)"]
    body = []
    for trial in trials:
        cells = [DASH if trial is None else str(trial)]
        for arm in arms:
            cells += _table4_cells(rows_by_arm_and_trial.get((arm.label, trial)))
        body.append(cells)
    return _table(header, body)


def _section_table4(arms):
    lines = ["## Table 4: time to localise and time to goal, per trial", ""]
    if not arms:
        return lines + ["No trials.", ""]
    # Row n: each arm's n-th trial (trial numbers run across the robots; the paper's rows
    # number each robot's trials).
    by_arm_trial = {}
    for arm in arms:
        for n, row in enumerate(sorted(arm.rows, key=_trial_key), start=1):
            by_arm_trial[(arm.label, n)] = row
    trials = list(range(1, max(len(arm.rows) for arm in arms) + 1))
    shown = trials[:TABLE4_MAX_TRIALS]
    lines += _table4_lines(arms, [_title(arm.label) for arm in arms], by_arm_trial, shown)
    if len(trials) > len(shown):
        lines += ["", "(The first %d of %d trials; all are in results.csv.)"
                  % (len(shown), len(trials))]
    lines += ["", "Where a trial did not reach the goal, its outcome stands in the goal cell, and "
              "in the localisation cell unless it localised first (the paper printed \"stuck\" "
              "in both).", ""]
    paper = _arms(paper_rows(), {"robots": list(PAPER_TABLE4)})
    paper_by_trial = {(arm.label, row["trial"]): row for arm in paper for row in arm.rows}
    paper_trials = sorted({row["trial"] for arm in paper for row in arm.rows})
    lines += ["The paper's Table 4, for comparison (it prints goal times as minutes.seconds, "
              "1.36 for 1 min 36 s; here in seconds):", ""]
    lines += _table4_lines(paper, [_title(arm.label) for arm in paper], paper_by_trial,
                           paper_trials)
    return lines + [""]


def _arm_summary_cells(label, localiser, rows, localised_count=None):
    reached = _reached(rows)
    localised = (localised_count if localised_count is not None
                 else len(_values(rows, "localise_time_s")))
    collisions = _values(rows, "collisions")
    recoveries = _values(rows, "recoveries")
    return [label, localiser, len(rows), localised, len(reached),
            _fmt_rate(len(reached), len(rows)),
            _fmt_spread(_values(reached, "localise_time_s"), 3),
            _fmt_spread(_values(reached, "goal_time_s"), 1),
            _fmt_spread(_values(reached, "goal_pos_err_m"), 3),
            _fmt_spread(_values(reached, "goal_yaw_err_rad"), 3),
            _fmt_spread(_values(rows, "final_pos_err_m"), 3),
            _fmt_spread(_values(rows, "final_yaw_err_rad"), 3),
            _fmt_spread(_values(rows, "rmse_pos_m"), 3),
            "%d" % sum(collisions) if collisions else DASH,
            "%d" % sum(recoveries) if recoveries else DASH]


def _section_per_arm(arms):
    header = ["Robot", "Localiser", "Trials", "Localised", "Reached", "Success (95 % CI)",
              "Localisation (s)", "Goal (s)", "Stopped off goal (m)", "(rad)",
              "Final pos. error (m)", "Final yaw error (rad)",
              "RMSE pos. (m)", "Collisions", "Recoveries"]
    paper = {arm.robot: arm for arm in _arms(paper_rows(), {"robots": list(PAPER_TABLE4)})}
    body, paper_shown = [], set()
    for arm in arms:
        body.append(_arm_summary_cells(arm.label, arm.localiser, arm.rows))
        is_last_of_robot = arm is [a for a in arms if a.robot == arm.robot][-1]
        if arm.robot in paper and is_last_of_robot:
            paper_arm = paper[arm.robot]
            body.append(_arm_summary_cells("%s (paper)" % arm.robot, PAPER_LOCALISER,
                                           paper_arm.rows, localised_count=len(paper_arm.rows)))
            paper_shown.add(arm.robot)
    for robot, paper_arm in paper.items():
        if robot not in paper_shown:
            body.append(_arm_summary_cells("%s (paper)" % robot, PAPER_LOCALISER, paper_arm.rows,
                                           localised_count=len(paper_arm.rows)))
    lines = ["## Per robot and localiser, beside the paper", ""]
    lines += _table(header, body)
    lines += ["", "Cells: mean %s sd (median). Times are over the trials that reached the goal, "
              "as the paper's averages are; \"stopped off goal\" is where the robot came "
              "to rest by ground truth, over the same trials; the localiser's errors over every "
              "trial that has them. The paper's "
              "\"Localised\" is from its text (\"able to localise in all five trials\"); it "
              "reports no errors, collisions or recoveries." % PLUS_MINUS, ""]
    return lines


def _section_outcomes(arms):
    header = ["Robot"] + list(results_table.OUTCOMES) + ["total"]
    body = []
    for arm in arms:
        counts = [sum(1 for row in arm.rows if row.get("outcome") == outcome)
                  for outcome in results_table.OUTCOMES]
        body.append([arm.label] + counts + [len(arm.rows)])
    lines = ["## Outcomes", ""] + _table(header, body) + [""]
    failed = [(arm, row) for arm in arms for row in sorted(arm.not_reached, key=_trial_key)]
    if not failed:
        return lines + ["Every trial reached the goal.", ""]
    lines += ["Trials that did not reach the goal:", ""]
    for arm, row in failed[:NOT_REACHED_MAX_LISTED]:
        reason = row.get("reason") or "no reason recorded"
        trial = row.get("trial")
        lines.append("- trial %s, %s (%s): %s %s %s" % (DASH if trial is None else trial,
                                                       arm.robot, arm.localiser,
                                                       row.get("outcome"), DASH, reason))
    if len(failed) > NOT_REACHED_MAX_LISTED:
        lines.append("- ... and %d more (see results.csv)" % (len(failed) - NOT_REACHED_MAX_LISTED))
    return lines + [""]


def _fails_more_often(first, second):
    """(p, sentence) of Fisher's exact test on not reached / reached between two arms."""
    fa, ra = len(first.not_reached), len(first.reached)
    fb, rb = len(second.not_reached), len(second.reached)
    counts = "%s %d/%d, %s %d/%d not reached" % (first.label, fa, fa + ra, second.label, fb,
                                                 fb + rb)
    if fa + fb == 0:
        return None, ("Every trial of both reached the goal (%s), so there is no difference in "
                      "failures to test." % counts)
    if ra + rb == 0:
        return None, ("No trial of either reached the goal (%s), so there is no difference in "
                      "failures to test." % counts)
    p = stats.fisher_exact(fa, ra, fb, rb)
    if p < SIGNIFICANCE_LEVEL:
        worse, better = (first, second) if fa / (fa + ra) > fb / (fb + rb) else (second, first)
        return p, ("The %s robot fails to reach the goal more often than the %s (%s, %s): "
                   "unlikely to be chance at the %.2f level." % (worse.label, better.label, counts,
                                                                _p_clause(p), SIGNIFICANCE_LEVEL))
    return p, ("No evidence that the two differ in how often they fail to reach the goal "
               "(%s, %s)." % (counts, _p_clause(p)))


def _faster(first, second, column, what, rows_of, decimals):
    """(p, sentence) of the Mann-Whitney U test on column between two arms."""
    x, y = _values(rows_of(first), column), _values(rows_of(second), column)
    if len(x) < 2 or len(y) < 2:
        return None, ("Too few times to compare %s (%s %d, %s %d; at least 2 each are needed)."
                      % (what, first.label, len(x), second.label, len(y)))
    _, p = stats.mann_whitney_u(x, y)
    mx, my = stats.median(x), stats.median(y)
    medians = "median %s %.*f s, %s %.*f s" % (first.label, decimals, mx, second.label,
                                               decimals, my)
    if p < SIGNIFICANCE_LEVEL:
        fast, slow = (first, second) if mx < my else (second, first)
        return p, ("The %s robot is faster than the %s at %s (%s, %s): unlikely to be chance "
                   "at the %.2f level." % (fast.label, slow.label, what, medians, _p_clause(p),
                                           SIGNIFICANCE_LEVEL))
    smallest_p = 2.0 / math.comb(len(x) + len(y), len(x))
    caveat = ""
    if smallest_p > SIGNIFICANCE_LEVEL:
        caveat = ("; with only %d and %d times no result could have reached the %.2f level"
                  % (len(x), len(y), SIGNIFICANCE_LEVEL))
    return p, ("No evidence that the two differ in %s (%s, %s)%s."
               % (what, medians, _p_clause(p), caveat))


QUESTIONS = (
    ("Does one robot fail to reach the goal more often?",
     "Fisher's exact, not reached vs reached", _fails_more_often),
    ("Does one robot reach the goal faster?", "Mann-Whitney U on goal_time_s of reached trials",
     lambda a, b: _faster(a, b, "goal_time_s", "time to goal", lambda arm: arm.reached, 1)),
    ("Do they localise equally fast?", "Mann-Whitney U on localise_time_s",
     lambda a, b: _faster(a, b, "localise_time_s", "time to localise", lambda arm: arm.rows, 3)),
)


def _section_questions(arms):
    lines = ["## The paper's questions", "",
             "The paper leaves open whether the robots differ or its five trials each were "
             "chance (\"more trials need to be undertaken\"). Two-sided tests at the %.2f level; "
             "the last column applies the same test to the paper's own trials."
             % SIGNIFICANCE_LEVEL, ""]
    paper_arms = _arms(paper_rows(), {"robots": list(PAPER_TABLE4)})
    paper_answers = [test(paper_arms[0], paper_arms[1]) for _, _, test in QUESTIONS]
    pairs = list(itertools.combinations(arms, 2))
    body, sentences = [], []
    for (question, test_name, test), paper_answer in zip(QUESTIONS, paper_answers):
        if pairs:
            for first, second in pairs:
                p, sentence = test(first, second)
                pair = "" if len(pairs) == 1 else " (%s vs %s)" % (first.label, second.label)
                body.append([question + pair, test_name, _fmt_p(p), _fmt_p(paper_answer[0])])
                sentences.append((question + pair, sentence, paper_answer[1]))
        else:
            only = arms[0].label if arms else "no robot"
            body.append([question, test_name, DASH, _fmt_p(paper_answer[0])])
            sentences.append((question, "Only one robot (%s) was run, so there is nothing to "
                              "compare it with." % only if arms else "No trials were run.",
                              paper_answer[1]))
    lines += _table(["Question", "Test", "p (ours)", "p (paper's trials)"], body) + [""]
    for number, (question, ours, papers) in enumerate(sentences, 1):
        lines += ["%d. **%s** Ours: %s The paper's trials: %s" % (number, question, ours, papers)]
    return lines + [""]


def _section_beside(arms):
    with_beside = [(arm, [row for row in arm.rows if row.get("beside")]) for arm in arms]
    with_beside = [(arm, rows) for arm, rows in with_beside if rows]
    if not with_beside:
        return []
    header = ["Robot", "Localiser", "Trials", "Final pos. error (m)", "RMSE pos. (m)",
              "Max pos. error (m)"]
    body, verdicts = [], []
    for arm, rows in with_beside:
        beside_names = sorted({str(row["beside"]) for row in rows})
        body.append([arm.robot, arm.localiser, len(rows),
                     _fmt_spread(_values(rows, "final_pos_err_m"), 3),
                     _fmt_spread(_values(rows, "rmse_pos_m"), 3),
                     _fmt_spread(_values(rows, "max_pos_err_m"), 3)])
        body.append([arm.robot, "%s (beside)" % "/".join(beside_names), len(rows),
                     _fmt_spread(_values(rows, "beside_final_pos_err_m"), 3),
                     _fmt_spread(_values(rows, "beside_rmse_pos_m"), 3),
                     _fmt_spread(_values(rows, "beside_max_pos_err_m"), 3)])
        paired = [(_number(r.get("rmse_pos_m")), _number(r.get("beside_rmse_pos_m")))
                  for r in rows]
        paired = [(a, b) for a, b in paired if a is not None and b is not None]
        if paired:
            wins = sum(1 for a, b in paired if a < b)
            verdicts.append("- %s: %s had the lower RMSE in %d of %d trials, %s in %d."
                            % (arm.robot, arm.localiser, wins, len(paired),
                               "/".join(beside_names), sum(1 for a, b in paired if b < a)))
    lines = ["## Localisers side by side", "",
             "The second localiser ran beside the first on the same trials, on the same data, "
             "without steering the robot.", ""]
    return lines + _table(header, body) + [""] + verdicts + ([""] if verdicts else [])


def summary_markdown(rows, config):
    """The report's text (Markdown): Table 4 for our trials, per-arm statistics beside the
    paper's, outcomes, the paper's questions tested, and the side-by-side localisers."""
    rows = list(rows or [])
    arms = _arms(rows, config)
    lines = _config_header(config, rows)
    lines += _section_table4(arms)
    lines += _section_per_arm(arms)
    lines += _section_outcomes(arms)
    lines += _section_questions(arms)
    lines += _section_beside(arms)
    return "\n".join(lines).rstrip() + "\n"


# ----------------------------------------------------------------------------- plots

def _read_pgm(path):
    """A binary (P5) or plain (P2) PGM as a 2-D uint8/uint16 numpy array, first row on top."""
    import numpy as np
    with open(path, "rb") as f:
        data = f.read()
    tokens, position = [], 0
    while len(tokens) < 4:
        while position < len(data) and data[position:position + 1].isspace():
            position += 1
        if data[position:position + 1] == b"#":
            position = data.index(b"\n", position) + 1
            continue
        start = position
        while position < len(data) and not data[position:position + 1].isspace():
            position += 1
        tokens.append(data[start:position])
    magic, width, height, maxval = tokens[0], int(tokens[1]), int(tokens[2]), int(tokens[3])
    if magic == b"P5":
        dtype = np.dtype(">u2") if maxval > 255 else np.uint8
        pixels = np.frombuffer(data, dtype=dtype, count=width * height, offset=position + 1)
    elif magic == b"P2":
        pixels = np.array(data[position:].split()[:width * height], dtype=np.int64)
    else:
        raise ValueError("%s: not a PGM (magic %r)" % (path, magic))
    image = pixels.reshape(height, width).astype(np.float64)
    return np.round(image * (255.0 / maxval)).astype(np.uint8)


def load_map(map_yaml):
    """The map_server YAML's image as grey levels (0 occupied .. 255 free, after `negate`),
    with its resolution, origin, extent [x0, x1, y0, y1] in metres and, for a world YAML
    (docs/world_format.md: a `map:` plus `solids:`), the solids."""
    import numpy as np
    import yaml
    with open(map_yaml) as f:
        description = yaml.safe_load(f) or {}
    solids = []
    if "image" not in description and "map" in description:
        solids = list(description.get("solids") or [])
        map_yaml = description["map"] if os.path.isabs(description["map"]) else os.path.join(
            os.path.dirname(os.path.abspath(map_yaml)), description["map"])
        with open(map_yaml) as f:
            description = yaml.safe_load(f) or {}
    if "image" not in description:
        raise ValueError("%s: neither a map_server YAML (image:) nor a world YAML (map:)"
                         % map_yaml)
    image_path = description["image"]
    if not os.path.isabs(image_path):
        image_path = os.path.join(os.path.dirname(os.path.abspath(map_yaml)), image_path)
    if image_path.lower().endswith(".pgm"):
        grey = _read_pgm(image_path)
    else:
        import matplotlib.image
        pixels = matplotlib.image.imread(image_path)
        if pixels.ndim == 3:
            pixels = pixels[..., :3].mean(axis=2)
        if pixels.dtype.kind == "f":
            pixels = pixels * 255.0
        grey = np.clip(np.round(pixels), 0, 255).astype(np.uint8)
    if int(description.get("negate", 0)):
        grey = 255 - grey
    resolution = float(description["resolution"])
    x0, y0 = float(description["origin"][0]), float(description["origin"][1])
    height, width = grey.shape
    return dict(image=grey, resolution=resolution, origin=(x0, y0),
                extent=[x0, x0 + width * resolution, y0, y0 + height * resolution],
                solids=solids)


def _draw_solids(axes, solids):
    """Outlines of a world's unmapped solids (boxes and cylinders) on the map."""
    from matplotlib.patches import Circle, Polygon
    for solid in solids:
        at = list(solid.get("at") or [0.0, 0.0])
        x, y, yaw = float(at[0]), float(at[1]), float(at[2]) if len(at) > 2 else 0.0
        style = dict(fill=False, edgecolor="#8c564b", linewidth=1.0, zorder=1)
        if "cylinder" in solid:
            axes.add_patch(Circle((x, y), float(solid["cylinder"][0]), **style))
        elif "box" in solid:
            half_x, half_y = float(solid["box"][0]) / 2.0, float(solid["box"][1]) / 2.0
            c, s = math.cos(yaw), math.sin(yaw)
            corners = [(x + c * dx - s * dy, y + s * dx + c * dy)
                       for dx, dy in ((-half_x, -half_y), (half_x, -half_y), (half_x, half_y),
                                      (-half_x, half_y))]
            axes.add_patch(Polygon(corners, closed=True, **style))


def _new_figure(width=8.0, height=6.0):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    figure = Figure(figsize=(width, height), dpi=PLOT_DPI)
    FigureCanvasAgg(figure)
    return figure


def _save(figure, path):
    with results_table.atomic_file(path, binary=True) as f:
        figure.savefig(f, dpi=PLOT_DPI, format="png")
    return path


def _robot_colours(robots):
    palette = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
               "#7f7f7f", "#bcbd22", "#17becf"]
    return {robot: palette[i % len(palette)] for i, robot in enumerate(robots)}


def _load_trajectories(out_dir, rows):
    """[(row, samples)] for the rows whose trajectory CSV exists and has samples."""
    loaded = []
    for row in rows:
        relative = row.get("trajectory")
        if not relative:
            continue
        path = relative if os.path.isabs(relative) else os.path.join(out_dir, relative)
        if not os.path.isfile(path):
            continue
        try:
            samples = results_table.read_trajectory(path)
        except (OSError, ValueError, KeyError) as error:
            warnings.warn("report: skipping the trajectory %s: %s" % (path, error))
            continue
        if samples:
            loaded.append((row, samples))
    return loaded


def _position_errors(samples, prefix):
    times, errors = [], []
    for s in samples:
        if s.get(prefix + "_x") is None or s.get(prefix + "_y") is None:
            continue
        times.append(s["t"])
        errors.append(math.hypot(s[prefix + "_x"] - s["true_x"], s[prefix + "_y"] - s["true_y"]))
    return times, errors


def _log_if_wide(axis_setter, values):
    positive = [v for v in values if v > 0]
    if positive and max(positive) / min(positive) > 300.0:
        axis_setter("log")


def _plot_trajectories(path, loaded, robots, colours, map_info):
    from matplotlib.lines import Line2D
    figure = _new_figure(9.0, 7.0)
    axes = figure.add_subplot(1, 1, 1)
    if map_info is not None:
        axes.imshow(map_info["image"], cmap="gray", vmin=0, vmax=255, origin="upper",
                    extent=map_info["extent"], interpolation="nearest", zorder=0)
        _draw_solids(axes, map_info["solids"])
    for row, samples in loaded:
        colour = colours.get(str(row.get("robot") or "?"), "k")
        axes.plot([s["true_x"] for s in samples], [s["true_y"] for s in samples], "-",
                  color=colour, linewidth=1.0, alpha=0.8, zorder=2)
        estimated = [s for s in samples if s.get("est_x") is not None]
        axes.plot([s["est_x"] for s in estimated], [s["est_y"] for s in estimated], "--",
                  color=colour, linewidth=0.8, alpha=0.8, zorder=2)
        start = (_number(row.get("start_x")), _number(row.get("start_y")))
        if None in start:
            start = (samples[0]["true_x"], samples[0]["true_y"])
        axes.plot(*start, "o", color=colour, markersize=6, markeredgecolor="k", zorder=3)
        goal = (_number(row.get("goal_x")), _number(row.get("goal_y")))
        if None not in goal:
            axes.plot(*goal, "*", color=colour, markersize=13, markeredgecolor="k", zorder=3)
    handles = [Line2D([], [], color=colours[robot], label=robot) for robot in robots
               if any(str(row.get("robot") or "?") == robot for row, _ in loaded)]
    handles += [Line2D([], [], color="k", linestyle="-", label="true"),
                Line2D([], [], color="k", linestyle="--", label="estimated")]
    axes.legend(handles=handles, loc="best", fontsize="small")
    axes.set_aspect("equal")
    if map_info is not None:
        axes.set_xlim(map_info["extent"][0], map_info["extent"][1])
        axes.set_ylim(map_info["extent"][2], map_info["extent"][3])
    axes.set_xlabel("x (m, map frame)")
    axes.set_ylabel("y (m, map frame)")
    axes.set_title("Trajectories: %d trial(s)" % len(loaded))
    axes.grid(True, alpha=0.3)
    return _save(figure, path)


def _plot_error_vs_time(path, loaded, robots, colours):
    from matplotlib.lines import Line2D
    shown = [r for r in robots if any(str(row.get("robot") or "?") == r for row, _ in loaded)]
    figure = _new_figure(max(6.0, 5.0 * len(shown)), 4.5)
    all_errors = []
    first_axes = None
    for index, robot in enumerate(shown):
        axes = figure.add_subplot(1, len(shown), index + 1, sharey=first_axes)
        first_axes = first_axes or axes
        beside_names = set()
        for row, samples in loaded:
            if str(row.get("robot") or "?") != robot:
                continue
            t0 = samples[0]["t"]
            for prefix, style in (("est", dict(color=colours[robot], linestyle="-")),
                                  ("beside", dict(color="0.45", linestyle="--"))):
                times, errors = _position_errors(samples, prefix)
                if errors:
                    axes.plot([t - t0 for t in times], errors, linewidth=0.7, alpha=0.7, **style)
                    all_errors += errors
                    if prefix == "beside":
                        beside_names.add(str(row.get("beside") or "second localiser"))
        handles = [Line2D([], [], color=colours[robot], label=_localisers_of(loaded, robot))]
        if beside_names:
            handles.append(Line2D([], [], color="0.45", linestyle="--",
                                  label="%s (beside)" % "/".join(sorted(beside_names))))
        axes.legend(handles=handles, fontsize="small")
        axes.set_title(robot)
        axes.set_xlabel("time since trial start (s, sim)")
        axes.grid(True, alpha=0.3)
        if index == 0:
            axes.set_ylabel("position error (m)")
    if first_axes is not None:
        _log_if_wide(first_axes.set_yscale, all_errors)
    figure.tight_layout()
    return _save(figure, path)


def _localisers_of(loaded, robot):
    names = sorted({str(row.get("localiser") or "?") for row, _ in loaded
                    if str(row.get("robot") or "?") == robot})
    return "/".join(names)


def _plot_error_cdf(path, loaded, robots, colours):
    series = {}
    for row, samples in loaded:
        robot = str(row.get("robot") or "?")
        for prefix, name_column, unnamed in (("est", "localiser", "localiser"),
                                             ("beside", "beside", "second localiser")):
            _, errors = _position_errors(samples, prefix)
            if errors:
                key = (robot, str(row.get(name_column) or unnamed), prefix)
                series.setdefault(key, []).extend(errors)
    figure = _new_figure(7.0, 5.0)
    axes = figure.add_subplot(1, 1, 1)
    rank = {robot: i for i, robot in enumerate(robots)}
    for (robot, localiser, prefix), errors in sorted(series.items(),
                                                     key=lambda kv: (rank.get(kv[0][0], 0),
                                                                     kv[0][2] != "est")):
        ordered = sorted(errors)
        fractions = [(i + 1) / len(ordered) for i in range(len(ordered))]
        axes.step(ordered, fractions, where="post", color=colours.get(robot, "k"),
                  linestyle="-" if prefix == "est" else "--",
                  label="%s / %s (%d samples)" % (robot, localiser, len(ordered)))
    _log_if_wide(axes.set_xscale, [e for errors in series.values() for e in errors])
    axes.set_xlabel("position error (m)")
    axes.set_ylabel("fraction of samples")
    axes.set_ylim(0.0, 1.0)
    axes.grid(True, alpha=0.3)
    axes.legend(loc="lower right", fontsize="small")
    axes.set_title("Position error, all samples")
    return _save(figure, path)


def _plot_goal_time(path, rows, robots, colours):
    import numpy as np
    paper = {arm.robot: arm for arm in _arms(paper_rows(), {"robots": list(PAPER_TABLE4)})}
    shown = list(robots) + [r for r in paper if r not in robots]
    figure = _new_figure(max(5.0, 2.2 * len(shown) + 1.5), 5.0)
    axes = figure.add_subplot(1, 1, 1)
    jitter = np.random.default_rng(0)
    labels, paper_labelled = [], False
    for position, robot in enumerate(shown):
        mine = [row for row in rows if str(row.get("robot") or "?") == robot]
        times = _values(_reached(mine), "goal_time_s")
        colour = colours.get(robot, "k")
        if times:
            axes.boxplot([times], positions=[position], widths=0.45, showfliers=False,
                         medianprops=dict(color=colour))
            axes.plot(position + jitter.uniform(-0.12, 0.12, len(times)), times, "o",
                      color=colour, alpha=0.6, markersize=4)
        if robot in paper:
            paper_times = _values(paper[robot].reached, "goal_time_s")
            axes.plot([position + 0.32] * len(paper_times), paper_times, "D", color="#d62728",
                      markersize=6, markerfacecolor="none",
                      label="_nolegend_" if paper_labelled else "paper (Table 4)")
            paper_labelled = paper_labelled or bool(paper_times)
        labels.append("%s\n%d/%d reached" % (robot, len(_reached(mine)), len(mine)))
    axes.set_xticks(range(len(shown)))
    axes.set_xticklabels(labels)
    axes.set_xlim(-0.6, len(shown) - 0.4)
    axes.set_ylabel("time to goal (s, sim)")
    axes.set_title("Time to goal, trials that reached it")
    axes.grid(True, axis="y", alpha=0.3)
    if paper_labelled:
        axes.legend(loc="best", fontsize="small")
    return _save(figure, path)


def plots(out_dir, rows, map_yaml=None):
    """Write trajectories.png, error_vs_time.png, error_cdf.png and goal_time.png into
    out_dir (those that have data to show); return the paths written."""
    rows = list(rows or [])
    os.makedirs(out_dir, exist_ok=True)
    robots = [arm.robot for arm in _arms(rows, {})]
    robots = list(dict.fromkeys(robots))
    colours = _robot_colours(robots + [r for r in PAPER_TABLE4 if r not in robots])
    loaded = _load_trajectories(out_dir, rows)
    map_info = None
    if map_yaml:
        try:
            map_info = load_map(map_yaml)
        except Exception as error:  # a report without its map beats no report
            warnings.warn("report: drawing the paths without a map: %s: %s" % (map_yaml, error))
    written = []
    if loaded or map_info is not None:
        written.append(_plot_trajectories(os.path.join(out_dir, "trajectories.png"), loaded,
                                          robots, colours, map_info))
    if any(_position_errors(samples, "est")[1] for _, samples in loaded):
        written.append(_plot_error_vs_time(os.path.join(out_dir, "error_vs_time.png"), loaded,
                                           robots, colours))
        written.append(_plot_error_cdf(os.path.join(out_dir, "error_cdf.png"), loaded, robots,
                                       colours))
    written.append(_plot_goal_time(os.path.join(out_dir, "goal_time.png"), rows, robots,
                                   colours))
    return written


# ----------------------------------------------------------------------------- HTML

def _inline_html(text):
    text = html.escape(text, quote=False)
    text = re.sub(r"`([^`]+)`", r"<code>\1</code>", text)
    return re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", text)


def _split_table_row(line):
    cells = re.split(r"(?<!\\)\|", line.strip().strip("|"))
    return [cell.strip().replace("\\|", "|") for cell in cells]


def markdown_to_html(markdown):
    """HTML of the Markdown this module writes: headings, pipe tables, lists, paragraphs."""
    out, paragraph, lines = [], [], markdown.splitlines()

    def flush_paragraph():
        if paragraph:
            out.append("<p>%s</p>" % _inline_html(" ".join(paragraph)))
            del paragraph[:]

    index = 0
    while index < len(lines):
        line = lines[index]
        stripped = line.strip()
        heading = re.match(r"^(#{1,6})\s+(.*)$", stripped)
        if not stripped:
            flush_paragraph()
            index += 1
        elif heading:
            flush_paragraph()
            level = len(heading.group(1))
            out.append("<h%d>%s</h%d>" % (level, _inline_html(heading.group(2)), level))
            index += 1
        elif stripped.startswith("|"):
            flush_paragraph()
            block = []
            while index < len(lines) and lines[index].strip().startswith("|"):
                block.append(lines[index])
                index += 1
            rows = [_split_table_row(row) for row in block
                    if not re.match(r"^\|?\s*:?-{3,}", row.strip())]
            out.append("<table>")
            for number, cells in enumerate(rows):
                tag = "th" if number == 0 else "td"
                out.append("<tr>%s</tr>" % "".join("<%s>%s</%s>" % (tag, _inline_html(c), tag)
                                                   for c in cells))
            out.append("</table>")
        elif re.match(r"^(- |\d+\. )", stripped):
            flush_paragraph()
            ordered = bool(re.match(r"^\d+\. ", stripped))
            tag = "ol" if ordered else "ul"
            out.append("<%s>" % tag)
            while index < len(lines) and re.match(r"^(- |\d+\. )", lines[index].strip()):
                item = re.sub(r"^(- |\d+\. )", "", lines[index].strip())
                out.append("<li>%s</li>" % _inline_html(item))
                index += 1
            out.append("</%s>" % tag)
        else:
            paragraph.append(stripped)
            index += 1
    flush_paragraph()
    return "\n".join(out)


HTML_STYLE = """
body { font-family: sans-serif; margin: 2em auto; max-width: 1200px; padding: 0 1em;
       color: #222; line-height: 1.4; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: left; }
th { background: #eee; }
tr:nth-child(even) td { background: #fafafa; }
figure { margin: 1em 0; }
img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #555; }
code { background: #f3f3f3; padding: 0 0.2em; }
"""


def _figure_html(out_dir, image):
    relative = os.path.relpath(os.path.abspath(image), os.path.abspath(out_dir))
    link = html.escape(relative.replace(os.sep, "/"), quote=True)
    caption = IMAGE_CAPTIONS.get(os.path.basename(image), os.path.basename(image))
    return ('<figure><a href="%s"><img src="%s" alt="%s"></a><figcaption>%s</figcaption>'
            '</figure>' % (link, link, html.escape(os.path.basename(image), quote=True),
                           html.escape(caption)))


def _write_text_atomically(path, text):
    with results_table.atomic_file(path) as f:
        f.write(text)
    return path


def index_html(out_dir, rows, config, images, summary=None):
    """Write out_dir/index.html: the summary, the plots (images) and screenshots/*.png, all
    linked relative to out_dir; return its path."""
    if summary is None:
        summary = summary_markdown(rows, config)
    screenshots = sorted(glob.glob(os.path.join(out_dir, "screenshots", "*.png")))
    images = [image if os.path.isabs(image) else os.path.join(out_dir, image)
              for image in (images or [])]
    parts = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
             "<title>whereami experiment report</title>", "<style>%s</style>" % HTML_STYLE,
             "</head>", "<body>", markdown_to_html(summary)]
    if images:
        parts.append("<h2>Plots</h2>")
        parts += [_figure_html(out_dir, image) for image in images]
    if screenshots:
        parts.append("<h2>Screenshots</h2>")
        parts += [_figure_html(out_dir, image) for image in screenshots]
    parts += ['<p><a href="results.csv">results.csv</a> \u00b7 <a href="summary.md">summary.md'
              '</a></p>', "</body>", "</html>", ""]
    return _write_text_atomically(os.path.join(out_dir, "index.html"), "\n".join(parts))


def write_report(out_dir, rows, config, map_yaml=None):
    """Write summary.md, the plots and index.html into out_dir; return the summary text.

    rows None reads out_dir/results.csv; config None reads out_dir/config.yaml if present.
    """
    if rows is None:
        rows = results_table.read_results(os.path.join(out_dir, "results.csv"))
    if config is None:
        config = {}
        config_path = os.path.join(out_dir, "config.yaml")
        if os.path.isfile(config_path):
            import yaml
            with open(config_path) as f:
                config = yaml.safe_load(f) or {}
    rows = list(rows)
    summary = summary_markdown(rows, config)
    _write_text_atomically(os.path.join(out_dir, "summary.md"), summary)
    images = plots(out_dir, rows, map_yaml=map_yaml)
    index_html(out_dir, rows, config, images, summary=summary)
    return summary


def main(argv=None):
    parser = argparse.ArgumentParser(description="(Re)write the report of an experiment "
                                     "directory from its results.csv and config.yaml.")
    parser.add_argument("out_dir")
    parser.add_argument("--map", dest="map_yaml", help="map_server YAML to draw under the paths")
    args = parser.parse_args(argv)
    write_report(args.out_dir, None, None, map_yaml=args.map_yaml)
    print("report: wrote %s" % os.path.join(args.out_dir, "index.html"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
