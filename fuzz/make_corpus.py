#!/usr/bin/python3
"""Writes the fuzz targets' seed corpora into fuzz/corpus/<target>/ (checked in; rerun after a
format change): small valid inputs of each parser, and a few that are almost valid."""
import os
import struct
import sys
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def write(target, name, data):
    d = os.path.join(HERE, "corpus", target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def png(width, height, colour_type, bit_depth, rows):
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(
            ">I", zlib.crc32(kind + body) & 0xFFFFFFFF)
    raw = b"".join(b"\x00" + r for r in rows)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height,
                                                              bit_depth, colour_type, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def main():
    # map_yaml: map_server YAMLs over tiny.pgm
    base = ("image: tiny.pgm\nresolution: 0.5\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
            "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    write("map_yaml", "trinary.yaml", base)
    write("map_yaml", "scale.yaml", base + "mode: scale\n")
    write("map_yaml", "raw_negate.yaml", base.replace("negate: 0", "negate: 1") + "mode: raw\n")
    write("map_yaml", "rotated.yaml", base.replace("[0.0, 0.0, 0.0]", "[-10.5, 3.25, 1.2]"))
    write("map_yaml", "flow.yaml", "{image: tiny.pgm, resolution: 0.05, origin: [1, 2, 3], "
          "negate: 0, occupied_thresh: 0.9, free_thresh: 0.1}\n")
    # map_image: PGM (binary, ASCII), PNG (grey, grey+alpha, RGB, 16-bit grey)
    write("map_image", "p5.pgm", b"P5\n4 3\n255\n" + bytes([255, 255, 0, 255, 255, 205, 255,
                                                           255, 0, 255, 255, 255]))
    write("map_image", "p2.pgm", "P2\n3 2\n255\n255 0 205\n0 255 128\n")
    write("map_image", "grey.png", png(3, 2, 0, 8, [b"\xff\x00\xcd", b"\x00\xff\x80"]))
    write("map_image", "grey_alpha.png", png(2, 2, 4, 8, [b"\xff\xff\x00\x80",
                                                          b"\xcd\x00\x00\xff"]))
    write("map_image", "rgb.png", png(2, 1, 2, 8, [b"\xff\xff\xff\x00\x00\x00"]))
    write("map_image", "grey16.png", png(2, 1, 0, 16, [b"\xff\xff\x00\x10"]))
    # world: world files on tiny.yaml
    write("world", "solids.yaml",
          "map: tiny.yaml\nwall_height: 1.0\nwall_colour: [0.8, 0.8, 0.8]\n"
          "spawn: [1.0, 0.5, 0.0]\nsolids:\n"
          "  - {name: post, cylinder: [0.12, 1.0], at: [0.5, 0.5], colour: [0.9, 0.1, 0.1], "
          "landmark: true}\n"
          "  - {name: bench, box: [0.8, 0.4, 0.25], at: [1.0, 1.0, 0.3]}\n")
    write("world", "plain.yaml", "map: tiny.yaml\n")
    with open(os.path.join(ROOT, "worlds", "arena.yaml")) as f:
        write("world", "arena.yaml", f.read().replace("../maps/arena.yaml", "tiny.yaml"))
    # urdf: both robots
    for robot in ("benchmark", "alternative"):
        with open(os.path.join(ROOT, "urdf", robot + ".urdf"), "rb") as f:
            write("urdf", robot + ".urdf", f.read())
    # params: the shipped EKF and navigation configs
    for name in ("ekf", "nav"):
        with open(os.path.join(ROOT, "config", name + ".yaml"), "rb") as f:
            write("params", name + ".yaml", f.read())
    # image: encoding index, width, height, step (uint32 LE), then the pixels
    def image(enc, w, h, step, pixels):
        return bytes([enc]) + struct.pack("<III", w, h, step) + pixels
    write("image", "rgb8.bin", image(0, 2, 2, 6, bytes(range(12))))
    write("image", "bgra8.bin", image(3, 2, 1, 8, bytes(range(8))))
    write("image", "padded.bin", image(1, 1, 2, 5, bytes(range(10))))
    write("image", "mono8.bin", image(4, 2, 2, 2, bytes(4)))
    # laser_scan: mount (7 doubles), 7 floats of the scan, node min/max (2 doubles), max_beams
    # (int8), intensities flag, the EKF's guess (3 doubles), then the ranges
    def scan(mount, head, node, beams, flag, ranges, guess=(2.0, 1.5, 0.1)):
        return (struct.pack("<7d", *mount) + struct.pack("<7f", *head) + struct.pack("<2d", *node)
                + struct.pack("<bB", beams, flag) + struct.pack("<3d", *guess)
                + struct.pack("<%df" % len(ranges), *ranges))
    level = (0.1, 0.0, 0.2, 0.0, 0.0, 0.0, 1.0)
    write("laser_scan", "level.bin", scan(level, (-1.5, 1.5, 0.5, 0.0, 0.1, 0.1, 10.0),
                                          (0.0, 0.0), 60, 1, [1.0, 2.0, float("inf"), 0.05,
                                                              float("nan"), 3.0, 9.9]))
    write("laser_scan", "flipped.bin", scan((0.0, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0),
                                            (3.1, -3.1, -0.2, 0.0, 0.1, 0.0, 30.0), (0.2, 8.0),
                                            -1, 0, [float(i) / 7 for i in range(40)]))
    # occupancy_grid: width, height (uint32), resolution (float), origin (7 doubles), cells
    def grid(w, h, res, origin, cells):
        return struct.pack("<IIf", w, h, res) + struct.pack("<7d", *origin) + bytes(cells)
    identity = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    write("occupancy_grid", "room.bin", grid(4, 3, 0.1, identity,
                                             [100, 100, 100, 100, 0, 0, 255, 100, 100, 100, 100,
                                              100]))
    write("occupancy_grid", "rotated.bin", grid(3, 2, 0.05, (1.0, -2.0, 0.0, 0.0, 0.0, 0.6, 0.8),
                                                [0, 50, 100, 255, 0, 0]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
