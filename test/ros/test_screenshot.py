#!/usr/bin/python3
"""rostest of scripts/screenshot.py (see screenshot.test): runs it against the benchmark robot
and checks the PNG it writes shows the map, the robot and the laser scan. The script waits for
its data and for rviz on conditions with timeouts; this test adds no sleeps."""
import os
import re
import struct
import subprocess
import sys
import tempfile
import unittest
import zlib

import rostest

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.normpath(os.path.join(HERE, "..", ".."))
WIDTH, HEIGHT = 1280, 800

# Colours of config/whereami.rviz as rviz draws them (top-down, default light):
BODY = (38, 89, 191)        # benchmark body material rgba 0.15 0.35 0.75, its lit top face
SCAN = (0, 230, 0)          # LaserScan flat squares, unlit
UNKNOWN = (112, 137, 134)   # Map display, 'map' scheme, unknown cells


def script():
    path = os.path.join(SOURCE, "scripts", "screenshot.py")
    if os.path.isfile(path):
        return path
    import roslib.packages
    found = roslib.packages.find_resource("whereami", "screenshot.py")
    assert found, "screenshot.py not found"
    return found[0]


def paeth(a, b, c):
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    return a if pa <= pb and pa <= pc else (b if pb <= pc else c)


def read_png(path):
    """(width, height, rgb bytes) of an 8-bit RGB or RGBA, non-interlaced PNG."""
    with open(path, "rb") as f:
        data = f.read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, ihdr = 8, [], None
    while pos < len(data):
        n, tag = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        pos += 12 + n
        if tag == b"IHDR":
            ihdr = struct.unpack(">IIBBBBB", body)
        elif tag == b"IDAT":
            idat.append(body)
        elif tag == b"IEND":
            break
    w, h, depth, ctype, _, _, interlace = ihdr
    assert depth == 8 and ctype in (2, 6) and interlace == 0, "unsupported PNG %s" % (ihdr,)
    bpp = 3 if ctype == 2 else 4
    raw = zlib.decompress(b"".join(idat))
    stride = w * bpp
    prev = bytearray(stride)
    rows = []
    for y in range(h):
        ftype = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        if ftype == 1:
            for i in range(bpp, stride):
                line[i] = (line[i] + line[i - bpp]) & 255
        elif ftype == 2:
            for i in range(stride):
                line[i] = (line[i] + prev[i]) & 255
        elif ftype == 3:
            for i in range(stride):
                left = line[i - bpp] if i >= bpp else 0
                line[i] = (line[i] + ((left + prev[i]) >> 1)) & 255
        elif ftype == 4:
            for i in range(stride):
                left = line[i - bpp] if i >= bpp else 0
                up_left = prev[i - bpp] if i >= bpp else 0
                line[i] = (line[i] + paeth(left, prev[i], up_left)) & 255
        rows.append(bytes(line))
        prev = line
    pixels = b"".join(rows)
    if bpp == 4:
        rgb = bytearray(w * h * 3)
        for c in range(3):
            rgb[c::3] = pixels[c::4]
        pixels = bytes(rgb)
    return w, h, pixels


def histogram(pixels):
    """{(r, g, b): number of pixels} of RGB bytes."""
    from collections import Counter
    return Counter(pixels[i:i + 3] for i in range(0, len(pixels), 3))


def count(hist, pred):
    return sum(k for c, k in hist.items() if pred(tuple(c)))


def near(c, ref, tol):
    return all(abs(a - b) <= tol for a, b in zip(c, ref))


class Screenshot(unittest.TestCase):
    def run_script(self, *args, **kw):
        return subprocess.run([sys.executable, script()] + list(args), stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, universal_newlines=True,
                              timeout=170, **kw)

    def test_screenshot_shows_map_robot_and_scan(self):
        out_dir = tempfile.mkdtemp(prefix="test_screenshot_")
        out = os.path.join(out_dir, "rviz.png")
        p = self.run_script("--out", out, "--timeout", "120",
                            "--config", os.path.join(SOURCE, "config", "whereami.rviz"))
        self.assertEqual(p.returncode, 0, p.stdout)
        self.assertIn("screenshot: wrote %s (%dx%d)" % (out, WIDTH, HEIGHT), p.stdout)
        self.assertTrue(os.path.isfile(out), out)

        w, h, px = read_png(out)
        self.assertEqual((w, h), (WIDTH, HEIGHT))
        px = histogram(px)
        n = {
            # the map: occupied cells near-black, free white, unknown margin grey-green
            "walls": count(px, lambda c: max(c) <= 8),
            "free": count(px, lambda c: min(c) >= 250),
            "unknown": count(px, lambda c: near(c, UNKNOWN, 6)),
            # the robot's body from above, and the scan's points
            "body": count(px, lambda c: near(c, BODY, 15)),
            "scan": count(px, lambda c: near(c, SCAN, 10)),
        }
        summary = ", ".join("%s %d px" % kv for kv in sorted(n.items()))
        # (rviz's own widgets alone have < 8000 near-black and < 110000 white pixels and none
        # of the map's unknown, the body's or the scan's colour)
        self.assertGreater(n["walls"], 20000, summary)
        self.assertGreater(n["free"], 200000, summary)
        self.assertGreater(n["unknown"], 20000, summary)
        self.assertGreater(n["body"], 100, summary)
        self.assertGreater(n["scan"], 300, summary)
        print("screenshot: %s" % summary)

    def test_no_master_is_a_clear_error(self):
        env = dict(os.environ, ROS_MASTER_URI="http://127.0.0.1:9")  # discard port: no master
        p = self.run_script("--out", os.path.join(tempfile.mkdtemp(), "x.png"),
                            "--timeout", "10", env=env)
        self.assertEqual(p.returncode, 1, p.stdout)
        self.assertTrue(re.search(r"screenshot: error: no ROS master", p.stdout), p.stdout)


if __name__ == "__main__":
    rostest.rosrun("whereami", "test_screenshot", Screenshot, sys.argv)
