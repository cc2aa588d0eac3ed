"""The experiment's results table (results.csv, one row per trial) and per-trial trajectory CSVs.

The first 16 columns of results.csv are the public contract (/work/shared/INTERFACES.md,
"Experiment output"); the rest say where and how the trial ran, what a second localiser
run beside the first made of it (beside_*), and where its trajectory CSV is (relative to
the output directory). Times are simulated seconds, empty when not reached. Writes are
atomic (temporary file, then os.replace); append_row flushes and fsyncs each row, so an
interrupted run keeps every finished trial.
"""
import contextlib
import csv
import io
import math
import os
import tempfile
import warnings

COLUMNS = (
    "trial", "robot", "localiser", "scenario", "seed", "outcome", "localise_time_s",
    "goal_time_s", "final_pos_err_m", "final_yaw_err_rad", "rmse_pos_m", "max_pos_err_m",
    "path_length_m", "collisions", "recoveries", "wall_time_s", "reason", "world", "planner",
    "controller", "real_time_factor", "start_x", "start_y", "start_yaw", "goal_x", "goal_y",
    "goal_yaw", "beside", "beside_final_pos_err_m", "beside_rmse_pos_m", "beside_max_pos_err_m",
    "trajectory", "converged_time_s", "goal_pos_err_m", "goal_yaw_err_rad",
)
CONTRACT_COLUMNS = COLUMNS[:16]
OUTCOMES = ("reached", "stuck", "collision", "timeout", "aborted", "crashed")
INT_COLUMNS = frozenset(("trial", "seed", "collisions", "recoveries"))
TEXT_COLUMNS = frozenset(("robot", "localiser", "scenario", "outcome", "reason", "world",
                          "planner", "controller", "beside", "trajectory"))
FLOAT_DECIMALS = 4

TRAJ_COLUMNS = ("t", "true_x", "true_y", "true_yaw", "est_x", "est_y", "est_yaw",
                "beside_x", "beside_y", "beside_yaw")
TRAJ_DECIMALS = 4


def _describe_row(index, row):
    parts = ["row %d" % index]
    for key in ("trial", "robot"):
        if row.get(key) not in (None, ""):
            parts.append("%s %s" % (key, row[key]))
    return ", ".join(parts)


def _format_float(value, decimals):
    if value is None:
        return ""
    value = float(value)
    if math.isnan(value):
        return ""
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    text = "%.*f" % (decimals, value)
    return "0" + text[2:] if text.startswith("-0") and float(text) == 0.0 else text


def format_cell(column, value, text_columns=TEXT_COLUMNS, int_columns=INT_COLUMNS,
                decimals=FLOAT_DECIMALS):
    """One CSV cell: None and NaN empty, text as is, integers checked, floats to `decimals`."""
    if value is None:
        return ""
    if column in text_columns:
        return str(value)
    if column in int_columns:
        if isinstance(value, float):
            if math.isnan(value):
                return ""
            if value != int(value):
                raise ValueError("%s must be an integer, got %r" % (column, value))
        return str(int(value))
    return _format_float(value, decimals)


def _validated_cells(index, row):
    """The row as a dict of CSV strings, every column present; ValueError if it is malformed."""
    where = _describe_row(index, row)
    unknown = sorted(set(row) - set(COLUMNS))
    if unknown:
        raise ValueError("%s: unknown column(s) %s (known: %s)"
                         % (where, ", ".join(unknown), ", ".join(COLUMNS)))
    outcome = row.get("outcome")
    if outcome not in OUTCOMES:
        raise ValueError("%s: outcome %r is not one of %s" % (where, outcome, "|".join(OUTCOMES)))
    cells = {}
    for column in COLUMNS:
        try:
            cells[column] = format_cell(column, row.get(column))
        except (TypeError, ValueError) as error:
            raise ValueError("%s: %s" % (where, error)) from None
    return cells


@contextlib.contextmanager
def atomic_file(path, binary=False, newline=None):
    """Open a new file beside `path` (its folder made if need be; umask permissions) for
    writing, and put it in place of `path` only when the block ends without an exception: a
    reader sees the old file or the whole new one, never half of it."""
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=".tmp",
                                         dir=directory)
    try:
        mask = os.umask(0)
        os.umask(mask)
        os.fchmod(handle, 0o666 & ~mask)
        if binary:
            f = os.fdopen(handle, "wb")
        else:
            f = os.fdopen(handle, "w", encoding="utf-8", newline=newline)
        with f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.unlink(temporary)
        raise


def _write_atomically(path, header, cell_rows):
    with atomic_file(path, newline="") as f:
        writer = csv.DictWriter(f, fieldnames=header, lineterminator="\n")
        writer.writeheader()
        writer.writerows(cell_rows)


def write_results(path, rows):
    """Write rows (dicts keyed by COLUMNS; None -> empty cell) to path, atomically."""
    cell_rows = [_validated_cells(index, row) for index, row in enumerate(rows, 1)]
    _write_atomically(path, COLUMNS, cell_rows)


def _drop_partial_last_line(path):
    """Cut a last line left without its newline by a writer that died mid-row."""
    with open(path, "rb+") as f:
        f.seek(0, os.SEEK_END)
        size = f.tell()
        if size == 0:
            return
        f.seek(size - 1)
        if f.read(1) == b"\n":
            return
        f.seek(0)
        content = f.read()
        keep = content.rfind(b"\n") + 1
        f.truncate(keep)
        warnings.warn("%s: dropped a half-written last line (%d bytes)" % (path, size - keep))


def append_row(path, row):
    """Append one row to path (creating it with its header), flushed to disk before returning."""
    existing = _count_data_lines(path) if os.path.exists(path) else None
    cells = _validated_cells((existing or 0) + 1, row)
    if existing is not None:
        _drop_partial_last_line(path)
        with open(path, newline="", encoding="utf-8") as f:
            header = next(csv.reader(f), None)
        if header is not None and tuple(header) != COLUMNS:
            raise ValueError("%s: its header is not results.COLUMNS; not appending to it" % path)
    else:
        header = None
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "a", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS, lineterminator="\n")
        if header is None:
            writer.writeheader()
        writer.writerow(cells)
        f.flush()
        os.fsync(f.fileno())


def _count_data_lines(path):
    with open(path, newline="", encoding="utf-8") as f:
        return max(0, sum(1 for _ in csv.reader(f)) - 1)


def _parse_cell(column, text, where):
    if text == "":
        return None
    if column in TEXT_COLUMNS or column not in COLUMNS:
        return text
    try:
        if column in INT_COLUMNS:
            try:
                return int(text)
            except ValueError:
                as_float = float(text)
                if as_float != int(as_float):
                    raise
                return int(as_float)
        return float(text)
    except ValueError:
        raise ValueError("%s: column %s: %r is not a number" % (where, column, text)) from None


def _complete_lines(path):
    """The file as a text stream, without a last line left half-written by a killed writer."""
    with open(path, newline="", encoding="utf-8") as f:
        text = f.read()
    if text and not text.endswith("\n"):
        cut = text.rfind("\n") + 1
        warnings.warn("%s: ignoring a half-written last line (%d characters)"
                      % (path, len(text) - cut))
        text = text[:cut]
    return io.StringIO(text, newline="")


def read_results(path):
    """The rows of a results.csv as dicts, numbers parsed (int or float) and '' as None.

    Columns missing from an older file come back as None; a half-written last line (a run
    killed mid-write) is ignored with a warning; an unknown outcome raises ValueError.
    """
    reader = csv.DictReader(_complete_lines(path))
    rows = []
    for index, raw in enumerate(reader, 1):
        where = "%s: %s" % (path, _describe_row(index, raw))
        if None in raw:
            raise ValueError("%s: more cells than header columns" % where)
        row = {column: None for column in COLUMNS}
        for column, text in raw.items():
            row[column] = _parse_cell(column, text if text is not None else "", where)
        if row["outcome"] not in OUTCOMES:
            raise ValueError("%s: outcome %r is not one of %s"
                             % (where, row["outcome"], "|".join(OUTCOMES)))
        rows.append(row)
    return rows


def _trajectory_cells(index, sample):
    if isinstance(sample, dict):
        unknown = sorted(set(sample) - set(TRAJ_COLUMNS))
        if unknown:
            raise ValueError("trajectory sample %d: unknown field(s) %s" % (index, unknown))
        values = [sample.get(column) for column in TRAJ_COLUMNS]
    else:
        values = list(sample)
        if not 4 <= len(values) <= len(TRAJ_COLUMNS):
            raise ValueError("trajectory sample %d: %d values, expected 4 to %d (%s)"
                             % (index, len(values), len(TRAJ_COLUMNS), ",".join(TRAJ_COLUMNS)))
        values += [None] * (len(TRAJ_COLUMNS) - len(values))
    if any(value is None for value in values[:4]):
        raise ValueError("trajectory sample %d: t and the true pose are required" % index)
    return {column: _format_float(value, TRAJ_DECIMALS)
            for column, value in zip(TRAJ_COLUMNS, values)}


def write_trajectory(path, samples):
    """Write samples (tuples in TRAJ_COLUMNS order, or dicts) to a CSV, atomically.

    An estimate the localiser did not have at that time (est_* or beside_*) may be None.
    """
    cell_rows = [_trajectory_cells(index, sample) for index, sample in enumerate(samples, 1)]
    _write_atomically(path, TRAJ_COLUMNS, cell_rows)


def read_trajectory(path):
    """The samples of a trajectory CSV as dicts keyed by TRAJ_COLUMNS (floats, '' -> None)."""
    samples = []
    for index, raw in enumerate(csv.DictReader(_complete_lines(path)), 1):
        sample = {}
        for column in TRAJ_COLUMNS:
            text = raw.get(column) or ""
            try:
                sample[column] = float(text) if text != "" else None
            except ValueError:
                raise ValueError("%s: sample %d: %s=%r is not a number"
                                 % (path, index, column, text)) from None
        samples.append(sample)
    return samples
