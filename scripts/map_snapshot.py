#!/usr/bin/python3
"""Draw the map a map server is serving: waits for the latched `map` topic, checks that the
`static_map` service serves the same grid, writes a PNG and prints a one-line summary.

    rosrun whereami map_snapshot.py --out arena.png [--timeout 30]

Colours: free white, occupied near-black, unknown grey; faint lines every metre; the map
frame's axes (x red, y green, 1 m long) at its origin. Exits 1 if nothing arrives in time or
the service and the topic disagree.
"""
import argparse
import math
import sys

import rospy
from nav_msgs.msg import OccupancyGrid
from nav_msgs.srv import GetMap
from whereami_tools.png import write_png

FREE, OCCUPIED, UNKNOWN = (255, 255, 255), (30, 30, 35), (190, 190, 200)
GRID_LINE, X_AXIS, Y_AXIS = (215, 225, 240), (220, 40, 40), (40, 170, 40)


def cell_colour(v):
    if v < 0:
        return UNKNOWN
    if v == 0:
        return FREE
    if v >= 100:
        return OCCUPIED
    shade = int(255 - 2.25 * v)  # scale-mode probabilities as shades of grey
    return (shade, shade, shade)


def render(msg, max_side=1200):
    info = msg.info
    w, h, res = info.width, info.height, info.resolution
    scale = max(1, int(round(max_side / float(max(w, h)))))
    ox, oy = info.origin.position.x, info.origin.position.y
    palette = {}
    rows = []
    for cy in range(h - 1, -1, -1):  # image top = grid's last row
        line = bytearray()
        for v in msg.data[cy * w:(cy + 1) * w]:
            c = palette.get(v)
            if c is None:
                c = palette[v] = bytes(cell_colour(v)) * scale
            line += c
        for _ in range(scale):
            rows.append(bytearray(line))
    W, H = w * scale, h * scale

    def px(x, y):  # map metres -> image pixel (ignores origin yaw, as most tools do)
        return int((x - ox) / res * scale), H - 1 - int((y - oy) / res * scale)

    def put(i, j, colour, only_free=False):
        if 0 <= i < W and 0 <= j < H:
            if only_free and rows[j][3 * i:3 * i + 3] != bytes(FREE):
                return
            rows[j][3 * i:3 * i + 3] = bytes(colour)

    x_min, x_max = ox, ox + w * res
    y_min, y_max = oy, oy + h * res
    for gx in range(int(math.ceil(x_min)), int(math.floor(x_max)) + 1):
        i, _ = px(gx, 0)
        for j in range(H):
            put(i, j, GRID_LINE, only_free=True)
    for gy in range(int(math.ceil(y_min)), int(math.floor(y_max)) + 1):
        _, j = px(0, gy)
        for i in range(W):
            put(i, j, GRID_LINE, only_free=True)
    if x_min <= 0 <= x_max and y_min <= 0 <= y_max:
        steps = int(1.0 / res * scale)
        for k in range(steps):
            for t in (-1, 0, 1):
                i0, j0 = px(0, 0)
                put(i0 + k, j0 + t, X_AXIS)
                put(i0 + t, j0 - k, Y_AXIS)
    return W, H, rows


def main():
    ap = argparse.ArgumentParser(description="Draw the served map to a PNG.")
    ap.add_argument("--out", required=True, help="PNG file to write")
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds to wait for the map")
    args = ap.parse_args(rospy.myargv()[1:])
    rospy.init_node("map_snapshot", anonymous=True)

    try:
        msg = rospy.wait_for_message("map", OccupancyGrid, timeout=args.timeout)
    except rospy.ROSException:
        print("map_snapshot: error: no map on '%s' within %.0f s" %
              (rospy.resolve_name("map"), args.timeout), file=sys.stderr)
        return 1
    try:
        rospy.wait_for_service("static_map", timeout=args.timeout)
        served = rospy.ServiceProxy("static_map", GetMap)().map
    except (rospy.ROSException, rospy.ServiceException) as e:
        print("map_snapshot: error: static_map failed: %s" % e, file=sys.stderr)
        return 1
    if served.info != msg.info or served.data != msg.data:
        print("map_snapshot: error: static_map and the map topic disagree", file=sys.stderr)
        return 1

    W, H, rows = render(msg)
    write_png(args.out, W, H, b"".join(bytes(r) for r in rows))
    n = float(len(msg.data)) or 1.0
    info = msg.info
    print("map_snapshot: %d x %d cells at %.3f m (%.1f x %.1f m), origin (%.2f, %.2f), "
          "frame '%s': free %.0f%%, occupied %.0f%%, unknown %.0f%%; static_map agrees; wrote %s"
          % (info.width, info.height, info.resolution, info.width * info.resolution,
             info.height * info.resolution, info.origin.position.x, info.origin.position.y,
             msg.header.frame_id, 100 * sum(1 for v in msg.data if v == 0) / n,
             100 * sum(1 for v in msg.data if v > 0) / n,
             100 * sum(1 for v in msg.data if v < 0) / n, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
