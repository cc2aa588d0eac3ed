#!/usr/bin/python3
"""Generate map_server maps (PGM + YAML) from readable descriptions.

    scripts/generate_maps.py            # regenerate every maps/descriptions/*.yaml
    scripts/generate_maps.py arena      # just one
    scripts/generate_maps.py --check    # fail if a committed map differs from its description

A description (maps/descriptions/NAME.yaml) gives the image's extent and a list of shapes
painted in order, later over earlier, in map-frame metres:

    resolution: 0.05            # m / pixel
    extent: [x0, y0, x1, y1]    # map-frame rectangle the image covers; (x0, y0) is its origin
    fill: unknown               # unknown | free | occupied: what nothing paints
    wall: 0.15                  # default wall thickness, m
    paint:
      - free: [x0, y0, x1, y1]          # free rectangle
      - box: [x0, y0, x1, y1]           # occupied rectangle
      - wall: [x0, y0, x1, y1]          # occupied segment, `wall` thick, square ends
        thick: 0.2                      #   (optional thickness for this one)
      - walls: [[x, y], [x, y], ...]    # polyline of walls
      - circle: [cx, cy, r]             # occupied disc
      - door: [x0, y0, x1, y1]          # free gap cut through walls along the segment

A pixel takes a shape's value when the pixel's centre lies inside the shape. Pixels are
written with map_saver's values: 254 free, 0 occupied, 205 unknown.
"""
import argparse
import math
import os
import sys

import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
MAPS = os.path.join(os.path.dirname(HERE), "maps")
DESCRIPTIONS = os.path.join(MAPS, "descriptions")
VALUES = {"free": 254, "occupied": 0, "unknown": 205}


class DescriptionError(Exception):
    pass


def numbers(value, count, what):
    if not isinstance(value, list) or len(value) != count or not all(
            isinstance(v, (int, float)) for v in value):
        raise DescriptionError("%s must be a list of %d numbers, got %r" % (what, count, value))
    return [float(v) for v in value]


class Canvas:
    def __init__(self, resolution, extent, fill):
        self.res = resolution
        self.x0, self.y0, x1, y1 = extent
        self.width = int(round((x1 - self.x0) / resolution))
        self.height = int(round((y1 - self.y0) / resolution))
        if self.width <= 0 or self.height <= 0:
            raise DescriptionError("extent %r is empty" % (extent,))
        # rows[0] is the bottom row (grid convention); flipped when written.
        self.rows = [bytearray([fill]) * self.width for _ in range(self.height)]

    def _paint(self, bbox, inside, value):
        """Set every pixel whose centre is within bbox and satisfies inside(x, y)."""
        bx0, by0, bx1, by1 = bbox
        i0 = max(0, int(math.floor((bx0 - self.x0) / self.res)))
        i1 = min(self.width - 1, int(math.ceil((bx1 - self.x0) / self.res)))
        j0 = max(0, int(math.floor((by0 - self.y0) / self.res)))
        j1 = min(self.height - 1, int(math.ceil((by1 - self.y0) / self.res)))
        for j in range(j0, j1 + 1):
            y = self.y0 + (j + 0.5) * self.res
            row = self.rows[j]
            for i in range(i0, i1 + 1):
                x = self.x0 + (i + 0.5) * self.res
                if inside(x, y):
                    row[i] = value

    def rect(self, r, value):
        x0, y0, x1, y1 = min(r[0], r[2]), min(r[1], r[3]), max(r[0], r[2]), max(r[1], r[3])
        self._paint((x0, y0, x1, y1), lambda x, y: x0 <= x <= x1 and y0 <= y <= y1, value)

    def segment(self, s, thick, value):
        ax, ay, bx, by = s
        length = math.hypot(bx - ax, by - ay)
        if length == 0.0:
            raise DescriptionError("segment %r has no length" % (s,))
        ux, uy = (bx - ax) / length, (by - ay) / length
        h = thick / 2.0

        def inside(x, y):
            along = (x - ax) * ux + (y - ay) * uy
            across = -(x - ax) * uy + (y - ay) * ux
            return -h <= along <= length + h and abs(across) <= h

        bbox = (min(ax, bx) - h, min(ay, by) - h, max(ax, bx) + h, max(ay, by) + h)
        self._paint(bbox, inside, value)

    def circle(self, c, value):
        cx, cy, r = c
        self._paint((cx - r, cy - r, cx + r, cy + r),
                    lambda x, y: (x - cx) ** 2 + (y - cy) ** 2 <= r * r, value)

    def pgm(self):
        header = b"P5\n%d %d\n255\n" % (self.width, self.height)
        return header + b"".join(bytes(row) for row in reversed(self.rows))


def render(desc, source):
    try:
        res = float(desc["resolution"])
        extent = numbers(desc["extent"], 4, "extent")
        fill = VALUES[desc.get("fill", "unknown")]
        wall = float(desc.get("wall", 0.15))
        paint = desc["paint"]
    except KeyError as e:
        raise DescriptionError("%s: missing or unknown field %s" % (source, e))
    if res <= 0:
        raise DescriptionError("%s: resolution must be positive" % source)
    canvas = Canvas(res, extent, fill)
    for n, shape in enumerate(paint):
        kinds = [k for k in ("free", "box", "wall", "walls", "circle", "door") if k in shape]
        if len(kinds) != 1:
            raise DescriptionError("%s: paint[%d] must have exactly one shape key, has %r" %
                                   (source, n, sorted(shape)))
        kind = kinds[0]
        try:
            if kind == "free":
                canvas.rect(numbers(shape[kind], 4, kind), VALUES["free"])
            elif kind == "box":
                canvas.rect(numbers(shape[kind], 4, kind), VALUES["occupied"])
            elif kind == "wall":
                canvas.segment(numbers(shape[kind], 4, kind), float(shape.get("thick", wall)),
                               VALUES["occupied"])
            elif kind == "walls":
                pts = [numbers(p, 2, "walls point") for p in shape[kind]]
                for a, b in zip(pts, pts[1:]):
                    canvas.segment(a + b, float(shape.get("thick", wall)), VALUES["occupied"])
            elif kind == "circle":
                canvas.circle(numbers(shape[kind], 3, kind), VALUES["occupied"])
            elif kind == "door":
                # Cut a little wider than any wall so no sliver of wall is left in the gap.
                canvas.segment(numbers(shape[kind], 4, kind),
                               float(shape.get("thick", wall)) + 4 * res, VALUES["free"])
        except DescriptionError as e:
            raise DescriptionError("%s: paint[%d] (%s): %s" % (source, n, kind, e))
    return canvas


def map_yaml(name, desc):
    x0, y0 = float(desc["extent"][0]), float(desc["extent"][1])
    title = desc.get("title", name)
    return ("# %s - generated by scripts/generate_maps.py from maps/descriptions/%s.yaml;\n"
            "# edit the description, not this file.\n"
            "image: %s.pgm\n"
            "resolution: %s\n"
            "origin: [%s, %s, 0.0]\n"
            "negate: 0\n"
            "occupied_thresh: 0.65\n"
            "free_thresh: 0.196\n"
            "mode: trinary\n") % (title, name, name, repr(float(desc["resolution"])),
                                  repr(x0), repr(y0))


def generate(name):
    source = os.path.join(DESCRIPTIONS, name + ".yaml")
    with open(source) as f:
        desc = yaml.safe_load(f)
    if not isinstance(desc, dict):
        raise DescriptionError("%s: expected a YAML mapping" % source)
    return render(desc, source).pgm(), map_yaml(name, desc).encode()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help="descriptions to render (default: all)")
    ap.add_argument("--check", action="store_true",
                    help="compare with the committed maps instead of writing them")
    args = ap.parse_args()
    names = args.names or sorted(
        f[:-5] for f in os.listdir(DESCRIPTIONS) if f.endswith(".yaml"))
    stale = []
    for name in names:
        try:
            pgm, yml = generate(name)
        except (DescriptionError, OSError, yaml.YAMLError) as e:
            print("generate_maps: error: %s" % e, file=sys.stderr)
            return 1
        for ext, data in ((".pgm", pgm), (".yaml", yml)):
            out = os.path.join(MAPS, name + ext)
            if args.check:
                try:
                    with open(out, "rb") as f:
                        same = f.read() == data
                except OSError:
                    same = False
                if not same:
                    stale.append(out)
            else:
                with open(out, "wb") as f:
                    f.write(data)
                print("wrote %s" % os.path.relpath(out))
    if stale:
        print("generate_maps: out of date with their descriptions (run scripts/generate_maps.py):"
              "\n  " + "\n  ".join(stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
