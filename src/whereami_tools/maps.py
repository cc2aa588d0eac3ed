"""Maps for the Python side: a map_server YAML (PGM or PNG image) or a world YAML (a map plus
solids, docs/world_format.md) read into a numpy grid of free / occupied / unknown cells, the
unmapped solids drawn in; clearance (distance to the nearest non-free cell) and the free
cells a robot can reach, for checking a start or goal and drawing random reachable pairs.

Cell classes follow map_server's trinary mode (the C++ side's map/cells.hpp): p = (255 - v) /
255 (v / 255 with negate), occupied when p > occupied_thresh, free when p < free_thresh.
"""
import collections
import math
import os

import numpy as np
import yaml

FREE, OCCUPIED, UNKNOWN = 0, 100, -1


class MapError(ValueError):
    """A map or world file that cannot be used; the message names the file."""


def _read_pgm(path):
    with open(path, "rb") as f:
        data = f.read()
    tokens, pos = [], 0
    while len(tokens) < 4:
        while data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        tokens.append(data[pos:end])
        pos = end
    if tokens[0] != b"P5":
        raise MapError("%s: not a binary PGM (P5)" % path)
    width, height, maxval = (int(t) for t in tokens[1:])
    pixels = np.frombuffer(data, dtype=np.uint8 if maxval < 256 else ">u2",
                           count=width * height, offset=pos + 1)
    return pixels.reshape(height, width).astype(np.float64) * (255.0 / maxval)


def _read_image(path):
    if not os.path.isfile(path):
        raise MapError("%s: no such image" % path)
    if path.lower().endswith(".pgm"):
        return _read_pgm(path)
    import matplotlib.image  # PNG
    img = matplotlib.image.imread(path)
    if img.ndim == 3:
        img = img[..., :3].mean(axis=2)
    return img.astype(np.float64) * (255.0 if img.max() <= 1.0 else 1.0)


class GridMap:
    """cells[row, col], row 0 at the map's origin (bottom), as an OccupancyGrid."""

    def __init__(self, cells, resolution, origin, source=""):
        self.cells, self.resolution, self.origin, self.source = cells, resolution, origin, source
        self.height, self.width = cells.shape
        self._clearance = None

    @classmethod
    def load(cls, path):
        """A map_server YAML, or a world YAML (its `map:` plus its solids)."""
        try:
            with open(path) as f:
                doc = yaml.safe_load(f)
        except (OSError, yaml.YAMLError) as e:
            raise MapError("%s: %s" % (path, e))
        if not isinstance(doc, dict):
            raise MapError("%s: not a map or world YAML" % path)
        if "map" in doc:
            grid = cls.load(os.path.join(os.path.dirname(path), doc["map"]))
            for solid in doc.get("solids") or []:
                grid.draw_solid(solid)
            grid.source = path
            grid.spawn = tuple(doc.get("spawn", (0.0, 0.0, 0.0)))
            return grid
        for key in ("image", "resolution", "origin"):
            if key not in doc:
                raise MapError("%s: no '%s'" % (path, key))
        img = _read_image(os.path.join(os.path.dirname(path), doc["image"]))
        p = img / 255.0 if doc.get("negate", 0) else (255.0 - img) / 255.0
        cells = np.full(p.shape, UNKNOWN, dtype=np.int8)
        cells[p > doc.get("occupied_thresh", 0.65)] = OCCUPIED
        cells[p < doc.get("free_thresh", 0.196)] = FREE
        grid = cls(np.flipud(cells).copy(), float(doc["resolution"]),
                   tuple(float(v) for v in doc["origin"][:2]), path)
        grid.spawn = (0.0, 0.0, 0.0)
        return grid

    def draw_solid(self, solid):
        """Mark a world file's box or cylinder solid occupied (its footprint on the floor)."""
        at = solid.get("at", (0.0, 0.0))
        yaw = at[3] if len(at) > 3 else 0.0
        ys, xs = np.mgrid[0:self.height, 0:self.width]
        wx = self.origin[0] + (xs + 0.5) * self.resolution - at[0]
        wy = self.origin[1] + (ys + 0.5) * self.resolution - at[1]
        if "box" in solid:
            c, s = math.cos(yaw), math.sin(yaw)
            u, v = c * wx + s * wy, -s * wx + c * wy
            inside = (np.abs(u) <= solid["box"][0] / 2) & (np.abs(v) <= solid["box"][1] / 2)
        elif "cylinder" in solid:
            inside = wx * wx + wy * wy <= solid["cylinder"][0] ** 2
        else:
            return
        self.cells[inside] = OCCUPIED
        self._clearance = None

    def cell_of(self, x, y):
        return (int(math.floor((y - self.origin[1]) / self.resolution)),
                int(math.floor((x - self.origin[0]) / self.resolution)))

    def world_of(self, row, col):
        return (self.origin[0] + (col + 0.5) * self.resolution,
                self.origin[1] + (row + 0.5) * self.resolution)

    def inside(self, x, y):
        r, c = self.cell_of(x, y)
        return 0 <= r < self.height and 0 <= c < self.width

    def clearance(self):
        """Distance (m) of every cell centre to the nearest cell that is not free (8-connected
        chamfer distance, within 8 % of Euclidean, to that cell's near face); the map's edge
        counts as an obstacle."""
        if self._clearance is None:
            inf = float(self.width + self.height)
            d = np.where(self.cells == FREE, inf, 0.0)
            d = np.pad(d, 1, constant_values=0.0)
            h, w = d.shape
            diag = math.sqrt(2.0)
            for r in range(1, h - 1):  # forward pass, then backward
                row, prev = d[r], d[r - 1]
                cand = np.minimum(np.minimum(prev[:-2] + diag, prev[1:-1] + 1.0), prev[2:] + diag)
                row[1:-1] = np.minimum(row[1:-1], cand)
                for c in range(1, w - 1):
                    if row[c - 1] + 1.0 < row[c]:
                        row[c] = row[c - 1] + 1.0
            for r in range(h - 2, 0, -1):
                row, nxt = d[r], d[r + 1]
                cand = np.minimum(np.minimum(nxt[:-2] + diag, nxt[1:-1] + 1.0), nxt[2:] + diag)
                row[1:-1] = np.minimum(row[1:-1], cand)
                for c in range(w - 2, 0, -1):
                    if row[c + 1] + 1.0 < row[c]:
                        row[c] = row[c + 1] + 1.0
            # centre-to-centre, less half a cell: to the obstacle cell's near face
            self._clearance = np.maximum(d[1:-1, 1:-1] - 0.5, 0.0) * self.resolution
        return self._clearance

    def clearance_at(self, x, y):
        r, c = self.cell_of(x, y)
        if not (0 <= r < self.height and 0 <= c < self.width):
            return 0.0
        return float(self.clearance()[r, c])

    def reachable(self, x, y, min_clearance):
        """Boolean grid of the cells a robot needing `min_clearance` m can reach from (x, y)."""
        ok = self.clearance() >= min_clearance
        seen = np.zeros_like(ok)
        r0, c0 = self.cell_of(x, y)
        if not (0 <= r0 < self.height and 0 <= c0 < self.width) or not ok[r0, c0]:
            return seen
        queue = collections.deque([(r0, c0)])
        seen[r0, c0] = True
        while queue:
            r, c = queue.popleft()
            for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                rr, cc = r + dr, c + dc
                if 0 <= rr < self.height and 0 <= cc < self.width and ok[rr, cc] \
                        and not seen[rr, cc]:
                    seen[rr, cc] = True
                    queue.append((rr, cc))
        return seen

    def random_pair(self, rng, min_clearance, min_distance, anchor=None, tries=1000,
                    pose_clearance=None):
        """A random (start, goal) of free poses, at least `min_distance` m apart, the goal
        reachable from the start by a robot needing `min_clearance` m; random headings. The
        poses themselves keep `pose_clearance` m (default `min_clearance`) from any obstacle:
        a robot turns on the spot at both, and its corners sweep wider than it drives.
        `anchor`: a pose in the component to draw from (default: the map's spawn)."""
        anchor = anchor or self.spawn
        region = self.reachable(anchor[0], anchor[1], min_clearance)
        if pose_clearance is not None:
            region = region & (self.clearance() >= pose_clearance)
        rows, cols = np.nonzero(region)
        if len(rows) == 0:
            raise MapError("%s: no free cell with %.2f m clearance reachable from (%.2f, %.2f)"
                           % (self.source, max(min_clearance, pose_clearance or 0.0),
                              anchor[0], anchor[1]))
        for _ in range(tries):
            i, j = rng.randrange(len(rows)), rng.randrange(len(rows))
            a, b = self.world_of(rows[i], cols[i]), self.world_of(rows[j], cols[j])
            if math.hypot(a[0] - b[0], a[1] - b[1]) >= min_distance:
                return ((a[0], a[1], rng.uniform(-math.pi, math.pi)),
                        (b[0], b[1], rng.uniform(-math.pi, math.pi)))
        raise MapError("%s: no two reachable free cells %.1f m apart" % (self.source,
                                                                          min_distance))
