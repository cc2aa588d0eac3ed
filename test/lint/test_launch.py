"""Bring-up lint: what the launch files start and with which parameters, read by roslaunch
itself (--nodes, --dump-params: the files are parsed, nothing runs)."""
import os
import unittest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
LAUNCH = os.path.join(ROOT, "launch", "alternative.launch")


def load(*args):
    """(full node names, {param name: value}) of alternative.launch with `args`."""
    import roslaunch.config
    os.environ["ROS_PACKAGE_PATH"] = ROOT + os.pathsep + os.environ.get("ROS_PACKAGE_PATH", "")
    config = roslaunch.config.load_config_default([(LAUNCH, list(args))], None, verbose=False)
    nodes = {(n.namespace.rstrip("/") + "/" + n.name) for n in config.nodes}
    return nodes, {k: v.value for k, v in config.params.items()}


def refusal(*args):
    """The error roslaunch gives for `args`, or None when it loads."""
    try:
        load(*args)
    except Exception as e:  # roslaunch's XmlParseException / RLException
        return str(e)
    return None


class LaunchLint(unittest.TestCase):
    def test_unknown_localiser_is_refused_by_name(self):
        self.assertIn("localiser_must_be_mcl_ekf_truth_or_none", refusal("localiser:=amcl"))

    def test_navigation_starts_move_base_with_the_planner_and_controller_asked_for(self):
        started, d = load("localiser:=mcl", "navigation:=true")
        self.assertIn("/move_base", started)
        self.assertEqual((d["/move_base/planner"], d["/move_base/controller"]), ("astar", "dwa"))
        self.assertEqual(d["/move_base/controller_frequency"], 10.0)  # Table 3
        _, d = load("navigation:=true", "planner:=ompl", "controller:=rpp")
        self.assertEqual((d["/move_base/planner"], d["/move_base/controller"]), ("ompl", "rpp"))
        self.assertEqual(d["/move_base/planner_frequency"], 0.0)  # OMPL: plan when needed
        started, _ = load("localiser:=mcl")
        self.assertNotIn("/move_base", started)

    def test_unknown_planner_or_controller_is_refused_by_name(self):
        self.assertIn("planner_must_be_astar_or_ompl",
                      refusal("navigation:=true", "planner:=navfn"))
        self.assertIn("controller_must_be_dwa_or_rpp",
                      refusal("navigation:=true", "controller:=teb"))

    def test_each_localiser_starts_its_node(self):
        for localiser, nodes in (("none", set()), ("truth", set()), ("mcl", {"/mcl"}),
                                 ("ekf", {"/ekf"})):
            started, _ = load("localiser:=" + localiser)
            self.assertEqual(started & {"/mcl", "/ekf"}, nodes, localiser)
            self.assertTrue({"/world", "/map_server", "/robot_state_publisher"} <= started)

    def test_no_spawn_given_means_the_world_files_spawn_for_world_and_localisers(self):
        office = os.path.join(ROOT, "worlds", "office.yaml")
        _, d = load("localiser:=mcl", "ekf_beside:=true", "world:=" + office)
        self.assertNotIn("/world/x", d)  # the world node takes its spawn from the file
        self.assertEqual(d["/mcl/initial_pose_world"], office)
        self.assertEqual(d["/ekf/initial_pose_world"], office)

    def test_a_given_spawn_goes_to_world_and_localiser_alike(self):
        for x in ("1.5", "0"):  # 0 as well: a zero must not read as "not given"
            _, d = load("localiser:=mcl", "x:=" + x, "y:=-2", "yaw:=0.5")
            pose = (float(x), -2.0, 0.5)
            self.assertEqual((d["/world/x"], d["/world/y"], d["/world/yaw"]), pose)
            self.assertEqual((d["/mcl/initial_pose_x"], d["/mcl/initial_pose_y"],
                              d["/mcl/initial_pose_a"]), pose)
            self.assertNotIn("/mcl/initial_pose_world", d)

    def test_the_world_node_is_told_the_urdf_file(self):
        _, d = load()
        self.assertEqual(d["/world/robot_description_file"],
                         os.path.join(ROOT, "urdf", "alternative.urdf"))


if __name__ == "__main__":
    unittest.main()


class EveryLaunchFileParses(unittest.TestCase):
    """roslaunch reads XML: a '--' inside a comment (an option named in prose) is invalid and
    only shows when the file is launched."""

    def test_every_launch_file_is_well_formed_xml(self):
        import glob
        import xml.dom.minidom
        files = [f for pattern in ("launch/*.launch", "launch/*.launch.xml", "launch/*/*.launch",
                                   "test/ros/*.test", "test/ros/data/*.launch")
                 for f in glob.glob(os.path.join(ROOT, pattern))]
        self.assertGreater(len(files), 10)
        for f in files:
            try:
                xml.dom.minidom.parse(f)
            except Exception as e:  # expat's ExpatError names line and column
                self.fail("%s: %s" % (os.path.relpath(f, ROOT), e))
