"""The time scale of slow builds (WHEREAMI_TIME_SCALE; docs/fuzzing.md, "Sanitizers"): the
world node runs every paced world at that fraction of its real_time_factor, and the scripts and
tests that wait in wall time give the world 1 / scale times as long. Unset or empty: 1."""
import math
import os

VARIABLE = "WHEREAMI_TIME_SCALE"


def parse_time_scale(text):
    """The scale written in `text`, a number in (0, 1]; "" or None is 1. ValueError names the
    variable and what is wrong."""
    if text is None or text == "":
        return 1.0
    try:
        scale = float(text)
    except ValueError:
        raise ValueError("%s=%r is not a number" % (VARIABLE, text)) from None
    if not (math.isfinite(scale) and 0.0 < scale <= 1.0):
        raise ValueError("%s=%r must be in (0, 1]" % (VARIABLE, text))
    return scale


def time_scale(environ=None):
    """The environment's scale (os.environ unless `environ` is given)."""
    return parse_time_scale((os.environ if environ is None else environ).get(VARIABLE))


def wall(seconds, environ=None):
    """`seconds` of wall time, as long as a slowed world needs for what takes `seconds` at
    full pace."""
    return seconds / time_scale(environ)
