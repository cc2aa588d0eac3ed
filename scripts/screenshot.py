#!/usr/bin/python3
"""Screenshot of rviz showing a running whereami stack: starts a private Xvfb (Mesa software
rendering), waits for the data rviz needs, starts rviz on that display with the project's
config, waits until rviz has drawn it, captures the screen to a PNG, and stops rviz and Xvfb.

    screenshot.py --out FILE.png [--config CONFIG.rviz] [--width 1280 --height 800]
                  [--timeout 60] [--series DIR]

Talks to the ROS master of ROS_MASTER_URI, which must already serve the stack (for example
`roslaunch whereami benchmark.launch localiser:=truth`). Needs only Debian's rviz, xvfb and
Mesa: the screen is read with libX11 through ctypes and the PNG is written with zlib (whereami_tools.png).
Prints `screenshot: wrote FILE.png (WxH)` and exits 0; on any failure prints what is missing
and exits 1. rviz and Xvfb are always stopped, also on error, timeout or a signal.
"""
import argparse
import collections
import ctypes
import ctypes.util
import os
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

from whereami_tools.png import write_png

RVIZ_NODE = "whereami_screenshot_rviz"
# The data the default config draws: (topic, type name for messages). tf is waited on too.
REQUIRED_TOPICS = (("/map", "nav_msgs/OccupancyGrid"), ("/scan", "sensor_msgs/LaserScan"))
FIXED_FRAME, ROBOT_FRAME = "map", "base_footprint"

STABLE_CAPTURES = 3        # this many consecutive captures nearly identical ...
CAPTURE_PERIOD = 1.0       # ... taken this many seconds apart
MAX_CHANGED = 0.01         # "nearly identical": at most this fraction of pixels changed
MIN_COLOURS = 64           # a drawn rviz window has many distinct colours,
MAX_DARK = 0.5             # and is not mostly black (an unpainted render panel is)
MIN_POINTS = 0.0002        # a flat-coloured scan display: this fraction of the screen in its colour
REQUEST_DELAY = 0.5        # s rviz is given to draw before a requested capture
MIN_WALLS = 0.015          # an opaque map: this fraction near-black (the UI alone has < 1 %)


class Failure(Exception):
    pass


def say(msg):
    print("screenshot: %s" % msg, flush=True)


# ----------------------------------------------------------------------------------------
# PNG


# ----------------------------------------------------------------------------------------
# X11 through ctypes (libX11 comes with Xvfb, Qt and rviz: no extra package)


class XImage(ctypes.Structure):
    _fields_ = [("width", ctypes.c_int), ("height", ctypes.c_int), ("xoffset", ctypes.c_int),
                ("format", ctypes.c_int), ("data", ctypes.c_void_p),
                ("byte_order", ctypes.c_int), ("bitmap_unit", ctypes.c_int),
                ("bitmap_bit_order", ctypes.c_int), ("bitmap_pad", ctypes.c_int),
                ("depth", ctypes.c_int), ("bytes_per_line", ctypes.c_int),
                ("bits_per_pixel", ctypes.c_int), ("red_mask", ctypes.c_ulong),
                ("green_mask", ctypes.c_ulong), ("blue_mask", ctypes.c_ulong),
                ("obdata", ctypes.c_void_p), ("funcs", ctypes.c_void_p * 6)]


class XWindowAttributes(ctypes.Structure):
    _fields_ = [("x", ctypes.c_int), ("y", ctypes.c_int), ("width", ctypes.c_int),
                ("height", ctypes.c_int), ("border_width", ctypes.c_int),
                ("depth", ctypes.c_int), ("visual", ctypes.c_void_p),
                ("root", ctypes.c_ulong), ("class_", ctypes.c_int),
                ("bit_gravity", ctypes.c_int), ("win_gravity", ctypes.c_int),
                ("backing_store", ctypes.c_int), ("backing_planes", ctypes.c_ulong),
                ("backing_pixel", ctypes.c_ulong), ("save_under", ctypes.c_int),
                ("colormap", ctypes.c_ulong), ("map_installed", ctypes.c_int),
                ("map_state", ctypes.c_int), ("all_event_masks", ctypes.c_long),
                ("your_event_mask", ctypes.c_long), ("do_not_propagate_mask", ctypes.c_long),
                ("override_redirect", ctypes.c_int), ("screen", ctypes.c_void_p)]


ERROR_HANDLER = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)


class X11Display:
    ZPixmap, IsViewable, AllPlanes = 2, 2, 0xFFFFFFFFFFFFFFFF

    def __init__(self, name):
        path = ctypes.util.find_library("X11") or "libX11.so.6"
        x = self.x = ctypes.CDLL(path)
        x.XOpenDisplay.restype = ctypes.c_void_p
        x.XOpenDisplay.argtypes = [ctypes.c_char_p]
        x.XDefaultRootWindow.restype = ctypes.c_ulong
        x.XDefaultRootWindow.argtypes = [ctypes.c_void_p]
        x.XGetImage.restype = ctypes.POINTER(XImage)
        x.XGetImage.argtypes = [ctypes.c_void_p, ctypes.c_ulong, ctypes.c_int, ctypes.c_int,
                                ctypes.c_uint, ctypes.c_uint, ctypes.c_ulong, ctypes.c_int]
        x.XDestroyImage.argtypes = [ctypes.POINTER(XImage)]
        x.XQueryTree.argtypes = [ctypes.c_void_p, ctypes.c_ulong,
                                 ctypes.POINTER(ctypes.c_ulong), ctypes.POINTER(ctypes.c_ulong),
                                 ctypes.POINTER(ctypes.POINTER(ctypes.c_ulong)),
                                 ctypes.POINTER(ctypes.c_uint)]
        x.XGetWindowAttributes.argtypes = [ctypes.c_void_p, ctypes.c_ulong,
                                           ctypes.POINTER(XWindowAttributes)]
        x.XFree.argtypes = [ctypes.c_void_p]
        x.XCloseDisplay.argtypes = [ctypes.c_void_p]
        x.XSync.argtypes = [ctypes.c_void_p, ctypes.c_int]
        # Xlib's default error handler exits the process (a window may vanish mid-query).
        self._handler = ERROR_HANDLER(lambda display, event: 0)
        x.XSetErrorHandler(self._handler)
        self.dpy = x.XOpenDisplay(name.encode())
        if not self.dpy:
            raise Failure("cannot open X display %s" % name)
        self.root = x.XDefaultRootWindow(self.dpy)

    def close(self):
        if self.dpy:
            self.x.XCloseDisplay(self.dpy)
            self.dpy = None

    def viewable_windows(self):
        """(width, height) of the mapped top-level windows."""
        x = self.x
        root, parent = ctypes.c_ulong(), ctypes.c_ulong()
        children, n = ctypes.POINTER(ctypes.c_ulong)(), ctypes.c_uint()
        if not x.XQueryTree(self.dpy, self.root, ctypes.byref(root), ctypes.byref(parent),
                            ctypes.byref(children), ctypes.byref(n)):
            return []
        out = []
        try:
            for i in range(n.value):
                attrs = XWindowAttributes()
                if (x.XGetWindowAttributes(self.dpy, children[i], ctypes.byref(attrs)) and
                        attrs.map_state == self.IsViewable):
                    out.append((attrs.width, attrs.height))
        finally:
            if children:
                x.XFree(children)
        return out

    def capture(self, width, height):
        """The root window as width*height*3 RGB bytes."""
        x = self.x
        x.XSync(self.dpy, 0)
        img = x.XGetImage(self.dpy, self.root, 0, 0, width, height, self.AllPlanes,
                          self.ZPixmap)
        if not img:
            raise Failure("XGetImage failed")
        try:
            im = img.contents
            if im.bits_per_pixel != 32:
                raise Failure("unsupported X visual: %d bits per pixel" % im.bits_per_pixel)
            data = ctypes.string_at(im.data, im.bytes_per_line * im.height)
            stride = im.bytes_per_line

            def byte_of(mask):
                shift = (mask & -mask).bit_length() - 1
                return shift // 8 if im.byte_order == 0 else 3 - shift // 8
            offs = [byte_of(m) for m in (im.red_mask, im.green_mask, im.blue_mask)]
        finally:
            x.XDestroyImage(img)
        if stride != 4 * width:
            data = b"".join(data[y * stride:y * stride + 4 * width] for y in range(height))
        rgb = bytearray(3 * width * height)
        for c, off in enumerate(offs):
            rgb[c::3] = data[off::4]
        return bytes(rgb)


# ----------------------------------------------------------------------------------------
# what a capture shows


def parse_colour(text):
    try:
        rgb = tuple(int(v) for v in str(text).split(";"))
    except ValueError:
        return None
    return rgb if len(rgb) == 3 and all(0 <= v <= 255 for v in rgb) else None


def expectations(config_path):
    """What a fully drawn frame of this config must show, read from its enabled displays:
    [(description, predicate on an (r, g, b) colour, minimum fraction of the screen)].
    A LaserScan/PointCloud in one flat colour must show that colour (its points are unlit),
    an opaque Map in the 'map' scheme its occupied cells (near-black), unless a costmap is
    drawn over it (move_base's costmaps tint the walls)."""
    try:
        import yaml
        with open(config_path) as f:
            cfg = yaml.safe_load(f) or {}
    except Exception:  # unreadable config: rviz will say; fall back to generic checks
        return []
    out = []

    def walk(displays):
        for d in displays or ():
            if not isinstance(d, dict) or not d.get("Enabled", False):
                continue
            cls = d.get("Class", "")
            if cls == "rviz/Group":
                walk(d.get("Displays"))
            elif (cls in ("rviz/LaserScan", "rviz/PointCloud", "rviz/PointCloud2") and
                  d.get("Color Transformer") == "FlatColor" and
                  float(d.get("Alpha", 1)) >= 0.99):
                c = parse_colour(d.get("Color"))
                if c:
                    out.append(("%s points (%s)" % (d.get("Name", cls), d.get("Color")),
                                lambda p, c=c: all(abs(a - b) <= 8 for a, b in zip(p, c)),
                                MIN_POINTS))
            elif (cls == "rviz/Map" and d.get("Color Scheme", "map") == "map" and
                  float(d.get("Alpha", 1)) >= 0.99):
                out.append(("%s occupied cells (near-black)" % d.get("Name", cls),
                            lambda p: max(p) <= 8, MIN_WALLS))
            elif cls == "rviz/Map" and d.get("Color Scheme") == "costmap":
                overlaid.append(d.get("Topic", ""))
    overlaid = []
    walk((cfg.get("Visualization Manager") or {}).get("Displays"))
    if overlaid and costmaps_published(overlaid):
        out = [e for e in out if "occupied cells" not in e[0]]
    return out


def costmaps_published(topics):
    """Whether any of these costmap topics has a publisher (navigation is running)."""
    try:
        import rosgraph
        published = {t for t, _ in rosgraph.Master("/whereami_screenshot").getPublishedTopics("")}
    except Exception:
        return False
    return any(t in published for t in topics)


def analyse(rgb, expected):
    """(distinct colours, fraction near-black, [names of expectations not met])."""
    n = float(len(rgb) // 3)
    counts = colour_counts(rgb)
    colours = [((c >> 16) & 255, (c >> 8) & 255, c & 255, k) for c, k in counts.items()]
    dark = sum(k for r, g, b, k in colours if max(r, g, b) <= 40) / n
    unmet = [name for name, pred, frac in expected
             if sum(k for r, g, b, k in colours if pred((r, g, b))) / n < frac]
    return len(counts), dark, unmet


def colour_counts(rgb):
    """Counter of 0xRRGGBB colours of an RGB buffer (C-speed: widen to 32-bit words first)."""
    n = len(rgb) // 3
    rgbx = bytearray(4 * n)
    rgbx[2::4] = rgb[0::3]   # little-endian words 0x00RRGGBB
    rgbx[1::4] = rgb[1::3]
    rgbx[0::4] = rgb[2::3]
    return collections.Counter(memoryview(rgbx).cast("I"))


def changed_fraction(a, b, width):
    """Fraction of pixels that differ between two same-size RGB captures."""
    if a is None or len(a) != len(b):
        return 1.0
    stride = 3 * width
    rows = len(a) // stride
    changed = 0
    for y in range(rows):
        ra, rb = a[y * stride:(y + 1) * stride], b[y * stride:(y + 1) * stride]
        if ra != rb:
            changed += sum(1 for i in range(0, stride, 3) if ra[i:i + 3] != rb[i:i + 3])
    return changed / float(rows * width)


# ----------------------------------------------------------------------------------------
# ROS


def check_master():
    import rosgraph
    uri = rosgraph.get_master_uri()
    try:
        rosgraph.Master("/whereami_screenshot").getPid()
    except Exception:
        raise Failure("no ROS master at %s: start the stack first (e.g. roslaunch whereami "
                      "benchmark.launch localiser:=truth)" % uri)


def wait_for_data(deadline):
    """Blocks until a message arrived on every REQUIRED_TOPICS and tf has
    FIXED_FRAME -> ROBOT_FRAME; raises Failure naming what is missing at the deadline."""
    import rospy
    import roslib.message
    import tf2_ros
    rospy.init_node("whereami_screenshot", anonymous=True, disable_signals=True)
    seen = {}
    lock = threading.Lock()
    subs = []
    for topic, type_name in REQUIRED_TOPICS:
        cls = roslib.message.get_message_class(type_name)

        def cb(_msg, topic=topic):
            with lock:
                seen[topic] = True
        subs.append(rospy.Subscriber(topic, cls, cb, queue_size=1))
    buf = tf2_ros.Buffer()
    listener = tf2_ros.TransformListener(buf)
    have_tf = False
    try:
        while True:
            if not have_tf:
                have_tf = buf.can_transform(FIXED_FRAME, ROBOT_FRAME, rospy.Time(0))
            with lock:
                missing = [t for t, _ in REQUIRED_TOPICS if t not in seen]
            if not have_tf:
                missing.append("tf %s -> %s" % (FIXED_FRAME, ROBOT_FRAME))
            if not missing:
                return
            if time.monotonic() > deadline:
                raise Failure("timed out waiting for the data rviz draws; never came: %s"
                              % ", ".join(missing))
            time.sleep(0.1)
    finally:
        for s in subs:
            s.unregister()
        listener.unregister()


def rviz_subscribed(node, topics):
    """True when our rviz node subscribes to every one of topics (its displays are up)."""
    import rosgraph
    try:
        _, subscribers, _ = rosgraph.Master("/whereami_screenshot").getSystemState()
    except Exception:
        return False
    subs = dict((t, nodes) for t, nodes in subscribers)
    return all(any(n.lstrip("/").startswith(node) for n in subs.get(t, ()))
               for t in topics)


# ----------------------------------------------------------------------------------------
# processes


def start_xvfb(width, height, log):
    """Starts Xvfb on a free display (it picks one and reports it through -displayfd)."""
    if not shutil.which("Xvfb"):
        raise Failure("Xvfb not found (Debian package xvfb)")
    rfd, wfd = os.pipe()
    try:
        proc = subprocess.Popen(
            ["Xvfb", "-displayfd", str(wfd), "-screen", "0", "%dx%dx24" % (width, height),
             "-nolisten", "tcp", "-noreset", "+extension", "GLX", "+extension", "RANDR"],
            pass_fds=(wfd,), stdin=subprocess.DEVNULL, stdout=log, stderr=log,
            start_new_session=True)
    finally:
        os.close(wfd)
    try:
        got = b""
        end = time.monotonic() + 20.0
        while not got.endswith(b"\n"):
            left = end - time.monotonic()
            ready = select.select([rfd], [], [], max(0.0, left))[0] if left > 0 else []
            if not ready:
                stop(proc)
                raise Failure("Xvfb did not report a display within 20 s")
            chunk = os.read(rfd, 64)
            if not chunk:
                stop(proc)
                raise Failure("Xvfb exited at start (exit code %s)" % proc.wait())
            got += chunk
    finally:
        os.close(rfd)
    return proc, ":" + got.decode().strip()


def stop(proc, grace=5.0):
    """Ends a process and its whole process group: SIGINT, then SIGTERM, then SIGKILL."""
    if proc is None or proc.poll() is not None:
        return
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=grace)
            break
        except subprocess.TimeoutExpired:
            continue
    try:  # members of the group that outlived its leader
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def tail(path, lines=15):
    try:
        with open(path, errors="replace") as f:
            return "".join(f.readlines()[-lines:])
    except OSError:
        return ""


def default_config():
    """whereami.rviz of the tree this script is in (source: ../config; install:
    ../../share/whereami/config), else of the package rospack finds."""
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [os.path.join(here, "..", "config", "whereami.rviz"),
                  os.path.join(here, "..", "..", "share", "whereami", "config", "whereami.rviz")]
    try:
        pkg = subprocess.run(["rospack", "find", "whereami"], stdout=subprocess.PIPE,
                             stderr=subprocess.DEVNULL, universal_newlines=True).stdout.strip()
        if pkg:
            candidates.append(os.path.join(pkg, "config", "whereami.rviz"))
    except OSError:
        pass
    for c in candidates:
        if os.path.isfile(c):
            return os.path.normpath(c)
    raise Failure("no whereami.rviz found (looked at %s)" % ", ".join(candidates))


def sized_config(src, dst, width, height):
    """Copies an rviz config with its window set to fill a width x height screen."""
    with open(src) as f:
        lines = f.read().splitlines()
    out, in_geometry, done = [], False, set()
    for line in lines:
        if line and not line.startswith(" "):
            in_geometry = line.rstrip() == "Window Geometry:"
        if in_geometry:
            for key, value in (("Width", width), ("Height", height), ("X", 0), ("Y", 0)):
                if line.startswith("  %s:" % key):
                    line = "  %s: %d" % (key, value)
                    done.add(key)
        out.append(line)
    if "Window Geometry:" not in lines:
        out.append("Window Geometry:")
    for key, value in (("Width", width), ("Height", height), ("X", 0), ("Y", 0)):
        if key not in done:
            idx = out.index("Window Geometry:") + 1
            out.insert(idx, "  %s: %d" % (key, value))
    with open(dst, "w") as f:
        f.write("\n".join(out) + "\n")


# ----------------------------------------------------------------------------------------


def take(args, workdir):
    deadline = time.monotonic() + args.timeout
    check_master()
    wait_for_data(deadline)

    config = os.path.join(workdir, "whereami.rviz")
    sized_config(args.config, config, args.width, args.height)
    xvfb_log = os.path.join(workdir, "xvfb.log")
    rviz_log = os.path.join(workdir, "rviz.log")
    xvfb = rviz = display = None
    try:
        with open(xvfb_log, "w") as log:
            xvfb, name = start_xvfb(args.width, args.height, log)
        display = X11Display(name)
        # Mesa's llvmpipe; HOME and the working directory in the scratch folder so that rviz's
        # recent-config list (~/.rviz) and Ogre's files stay out of the user's; ROS logs stay
        # where the caller's go.
        env = dict(os.environ, DISPLAY=name, LIBGL_ALWAYS_SOFTWARE="1",
                   GALLIUM_DRIVER="llvmpipe", QT_QPA_PLATFORM="xcb", QT_X11_NO_MITSHM="1",
                   XDG_RUNTIME_DIR=workdir, HOME=workdir,
                   ROS_HOME=os.environ.get("ROS_HOME") or
                   os.path.join(os.path.expanduser("~"), ".ros"))
        env.pop("WAYLAND_DISPLAY", None)
        if not shutil.which("rviz"):
            raise Failure("rviz not found (Debian package rviz)")
        node = "%s_%d" % (RVIZ_NODE, os.getpid())
        with open(rviz_log, "w") as log:
            rviz = subprocess.Popen(["rviz", "-d", config, "__name:=" + node],
                                    stdin=subprocess.DEVNULL, stdout=log, stderr=log,
                                    env=env, cwd=workdir, start_new_session=True)

        def check(what):
            if rviz.poll() is not None:
                raise Failure("rviz exited (code %s) %s; its log ends:\n%s"
                              % (rviz.returncode, what, tail(rviz_log)))
            if xvfb.poll() is not None:
                raise Failure("Xvfb exited (code %s) %s; its log ends:\n%s"
                              % (xvfb.returncode, what, tail(xvfb_log)))
            if time.monotonic() > deadline:
                raise Failure("timed out (--timeout %g s) %s; rviz's log ends:\n%s"
                              % (args.timeout, what, tail(rviz_log)))

        what = "waiting for the rviz window to be mapped"
        while not any(w >= args.width // 2 and h >= args.height // 2
                      for w, h in display.viewable_windows()):
            check(what)
            time.sleep(0.2)
        what = "waiting for rviz's displays to subscribe to %s" % ", ".join(
            t for t, _ in REQUIRED_TOPICS)
        while not rviz_subscribed(node, [t for t, _ in REQUIRED_TOPICS]):
            check(what)
            time.sleep(0.2)

        expected = [] if args.no_content_check else expectations(config)
        prev, stable, last = None, 0, None
        while True:
            what = ("waiting for a drawn, settled rviz frame (last capture: %s)" % last)
            check(what)
            t0 = time.monotonic()
            rgb = display.capture(args.width, args.height)
            colours, dark, unmet = analyse(rgb, expected)
            changed = changed_fraction(prev, rgb, args.width)
            if colours < MIN_COLOURS:
                unmet.append("at least %d colours" % MIN_COLOURS)
            if dark > MAX_DARK:
                unmet.append("not mostly black")
            last = ("%d colours, %.1f%% dark, %.2f%% changed since the last, %s"
                    % (colours, 100 * dark, 100 * changed,
                       "missing: " + "; ".join(unmet) if unmet else "all displays' data seen"))
            if args.verbose:
                say(last)
            stable = stable + 1 if (not unmet and changed <= MAX_CHANGED) else 0
            if stable >= STABLE_CAPTURES - 1:
                break
            prev = rgb
            time.sleep(max(0.0, CAPTURE_PERIOD - (time.monotonic() - t0)))
        out_dir = os.path.dirname(os.path.abspath(args.out))
        os.makedirs(out_dir, exist_ok=True)
        write_png(args.out, args.width, args.height, rgb)
        if args.series:
            say("wrote %s (%dx%d); now capturing on request in %s"
                % (args.out, args.width, args.height, args.series))
            serve_series(args, display, check)
    finally:
        stop(rviz)
        if display is not None:
            display.close()
        stop(xvfb)


def serve_series(args, display, check):
    """--series DIR: while the scene moves, capture on request: for each DIR/NAME.request a
    capture (rviz given REQUEST_DELAY s to draw what it has) to DIR/NAME.png, the request then
    removed; until DIR/done appears. The experiment's trial node asks at its moments."""
    done = os.path.join(args.series, "done")
    while not os.path.exists(done):
        check("waiting for a capture request in %s" % args.series)
        requests = sorted(f for f in os.listdir(args.series) if f.endswith(".request"))
        for req in requests:
            time.sleep(REQUEST_DELAY)
            rgb = display.capture(args.width, args.height)
            png = os.path.join(args.series, req[:-len(".request")] + ".png")
            write_png(png, args.width, args.height, rgb)
            os.remove(os.path.join(args.series, req))
            say("wrote %s" % png)
        time.sleep(0.05)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, help="PNG file to write")
    p.add_argument("--config", help="rviz config (default: whereami's config/whereami.rviz)")
    p.add_argument("--width", type=int, default=1280)
    p.add_argument("--height", type=int, default=800)
    p.add_argument("--timeout", type=float, default=60.0,
                   help="overall limit in seconds of wall time (default 60)")
    p.add_argument("--no-content-check", action="store_true",
                   help="accept any settled frame: skip the checks derived from the config "
                        "(scan points in their flat colour, the map's occupied cells)")
    p.add_argument("--verbose", action="store_true", help="print each capture's statistics")
    p.add_argument("--series", metavar="DIR",
                   help="after --out, keep rviz running and capture DIR/NAME.png for every "
                        "DIR/NAME.request that appears, until DIR/done exists (--timeout "
                        "covers the whole series)")
    args = p.parse_args([a for a in (argv if argv is not None else sys.argv[1:])
                         if not a.startswith("__")])  # drop ROS remappings (rosrun, roslaunch)

    def on_signal(signum, _frame):
        for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):  # let the cleanup finish
            signal.signal(sig, signal.SIG_IGN)
        raise Failure("stopped by signal %d" % signum)
    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGHUP, on_signal)

    workdir = tempfile.mkdtemp(prefix="whereami_screenshot_")
    try:
        if args.width < 320 or args.height < 240:
            raise Failure("--width/--height must be at least 320x240")
        args.config = os.path.abspath(args.config) if args.config else default_config()
        if not os.path.isfile(args.config):
            raise Failure("no rviz config %s" % args.config)
        take(args, workdir)
    except Failure as e:
        print("screenshot: error: %s" % e, file=sys.stderr, flush=True)
        return 1
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    say("wrote %s (%dx%d)" % (args.out, args.width, args.height))
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    os._exit(code)  # rospy's threads must not keep a finished screenshot waiting
