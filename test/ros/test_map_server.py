#!/usr/bin/python3
"""rostest of whereami's map_server (see map_server.test)."""
import math
import os
import subprocess
import sys
import tempfile
import threading
import unittest

import rospy
import rostest
import roslib.packages
import yaml
from nav_msgs.msg import MapMetaData, OccupancyGrid
from nav_msgs.srv import GetMap

TIMEOUT = 30.0
MAP_YAML = None  # set from --map


def read_pgm(path):
    """Independent P5 reader: (width, height, pixel rows top first)."""
    with open(path, "rb") as f:
        data = f.read()
    fields, pos = [], 2
    assert data[:2] == b"P5", path
    while len(fields) < 3:
        while data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos)
            continue
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        fields.append(int(data[pos:end]))
        pos = end
    pos += 1
    w, h, _ = fields
    px = data[pos:pos + w * h]
    return w, h, [list(px[r * w:(r + 1) * w]) for r in range(h)]


def expected_trinary(yaml_path):
    with open(yaml_path) as f:
        meta = yaml.safe_load(f)
    image = os.path.join(os.path.dirname(yaml_path), meta["image"])
    w, h, rows = read_pgm(image)
    occ_th, free_th = float(meta["occupied_thresh"]), float(meta["free_thresh"])
    grid = []
    for r in reversed(rows):  # grid row 0 is the image's bottom row
        for p in r:
            occ = (255 - p) / 255.0
            grid.append(100 if occ > occ_th else 0 if occ < free_th else -1)
    return meta, w, h, grid


class Latest:
    def __init__(self, topic, cls):
        self.msg, self.count, self.event = None, 0, threading.Event()
        self.sub = rospy.Subscriber(topic, cls, self.cb)

    def cb(self, msg):
        self.msg = msg
        self.count += 1
        self.event.set()

    def wait(self):
        assert self.event.wait(TIMEOUT), "nothing on %s within %.0f s" % (self.sub.name, TIMEOUT)
        return self.msg


class MapServerTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_map_server")
        # The server publishes before it advertises static_map: once the service exists, the
        # one and only publication has happened, so a subscriber that still gets the map
        # proves the topic is latched.
        rospy.wait_for_service("static_map", timeout=TIMEOUT)
        rospy.wait_for_service("tiny/static_map", timeout=TIMEOUT)

    def test_map_is_latched_and_equals_the_file(self):
        meta, w, h, grid = expected_trinary(MAP_YAML)
        msg = Latest("map", OccupancyGrid).wait()
        self.assertEqual(msg.header.frame_id, "map")
        self.assertEqual((msg.info.width, msg.info.height), (w, h))
        self.assertAlmostEqual(msg.info.resolution, meta["resolution"], places=6)
        self.assertAlmostEqual(msg.info.origin.position.x, meta["origin"][0], places=9)
        self.assertAlmostEqual(msg.info.origin.position.y, meta["origin"][1], places=9)
        self.assertEqual(list(msg.data), grid)

    def test_metadata_is_latched_and_matches_the_map(self):
        info = Latest("map_metadata", MapMetaData).wait()
        msg = Latest("map", OccupancyGrid).wait()
        self.assertEqual(info, msg.info)

    def test_static_map_service_serves_the_same_grid(self):
        served = rospy.ServiceProxy("static_map", GetMap)().map
        msg = Latest("map", OccupancyGrid).wait()
        self.assertEqual(served.info, msg.info)
        self.assertEqual(served.header.frame_id, "map")
        self.assertEqual(list(served.data), list(msg.data))

    def test_hand_made_map_and_frame_id(self):
        msg = Latest("tiny/map", OccupancyGrid).wait()
        self.assertEqual(msg.header.frame_id, "tiny_frame")
        self.assertEqual((msg.info.width, msg.info.height), (3, 2))
        self.assertAlmostEqual(msg.info.resolution, 0.1, places=6)
        o = msg.info.origin
        self.assertAlmostEqual(o.position.x, 1.0)
        self.assertAlmostEqual(o.position.y, -2.0)
        self.assertAlmostEqual(2 * math.atan2(o.orientation.z, o.orientation.w), 0.5, places=9)
        # image rows (top first) 0 254 205 / 255 100 50  ->  grid rows (bottom first)
        self.assertEqual(list(msg.data), [0, -1, 100,
                                          100, 0, -1])
        served = rospy.ServiceProxy("tiny/static_map", GetMap)().map
        self.assertEqual(list(served.data), list(msg.data))

    def test_deprecated_image_resolution_form_reads_negate_and_thresholds(self):
        # `map_server IMAGE RESOLUTION`, as ROS map_server: origin 0, trinary, and ~negate,
        # ~occupied_thresh, ~free_thresh from private parameters. An anonymous name, so it
        # runs beside the other two map_servers.
        binary = roslib.packages.find_node("whereami", "map_server")[0]
        image = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "tiny.pgm")
        proc = subprocess.Popen([binary, image, "0.25", "__ns:=legacy", "_negate:=1",
                                 "_occupied_thresh:=0.5", "_free_thresh:=0.1"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                universal_newlines=True)
        try:
            msg = Latest("legacy/map", OccupancyGrid).wait()
        finally:
            proc.terminate()
            _, err = proc.communicate(timeout=TIMEOUT)
        self.assertEqual((msg.info.width, msg.info.height), (3, 2))
        self.assertAlmostEqual(msg.info.resolution, 0.25, places=6)
        self.assertEqual((msg.info.origin.position.x, msg.info.origin.position.y), (0.0, 0.0))
        # negate: occupancy = pixel / 255. Image rows (top first) 0 254 205 / 255 100 50;
        # occupied above 0.5, free below 0.1; grid rows bottom first.
        self.assertEqual(list(msg.data), [100, -1, -1,
                                          0, 100, 100])
        self.assertIn("deprecated", err)

    def test_bad_input_exits_non_zero_with_one_line(self):
        binary = roslib.packages.find_node("whereami", "map_server")
        self.assertTrue(binary, "map_server binary not found")
        tmp = tempfile.mkdtemp()
        bad_mode = os.path.join(tmp, "bad_mode.yaml")
        with open(bad_mode, "w") as f:
            f.write("image: x.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: fuzzy\n")
        no_image = os.path.join(tmp, "no_image.yaml")
        with open(no_image, "w") as f:
            f.write("image: absent.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
        cases = [(os.path.join(tmp, "missing.yaml"), os.path.join(tmp, "missing.yaml")),
                 (bad_mode, bad_mode),
                 (no_image, os.path.join(tmp, "absent.pgm"))]
        not_a_number = ([os.path.join(tmp, "x.pgm"), "0.05m"], "0.05m")
        cases = [([arg], named) for arg, named in cases] + [not_a_number]
        for args, named in cases:
            arg = " ".join(args)
            p = subprocess.run([binary[0]] + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               timeout=TIMEOUT, universal_newlines=True)
            self.assertEqual(p.returncode, 1, arg)
            lines = p.stderr.strip().splitlines()
            self.assertEqual(len(lines), 1, p.stderr)
            self.assertIn(named, lines[0])


if __name__ == "__main__":
    args = rospy.myargv(sys.argv)
    if "--map" in args:
        i = args.index("--map")
        MAP_YAML = args[i + 1]
        del args[i:i + 2]
    sys.argv = args
    rostest.rosrun("whereami", "test_map_server", MapServerTest, sys.argv)
