"""Project lint: dependencies listed once, generated maps fresh, the core free of ROS."""
import os
import re
import subprocess
import sys
import unittest
import xml.etree.ElementTree as ET

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DEP_TAGS = ("depend", "build_depend", "exec_depend", "test_depend", "buildtool_depend",
            "build_export_depend")


def listed_keys():
    keys = set()
    with open(os.path.join(ROOT, "scripts", "debian-packages.txt")) as f:
        for line in f:
            fields = line.split("#", 1)[0].split()
            keys.update(fields[1:])
    return keys


class ProjectLint(unittest.TestCase):
    def test_every_package_xml_dependency_is_installed_by_the_scripts(self):
        tree = ET.parse(os.path.join(ROOT, "package.xml"))
        deps = {e.text.strip() for tag in DEP_TAGS for e in tree.getroot().iter(tag)}
        missing = sorted(deps - listed_keys())
        self.assertEqual(missing, [], "package.xml dependencies with no line in "
                         "scripts/debian-packages.txt: %s" % missing)
        undeclared = sorted(listed_keys() - deps)
        self.assertEqual(undeclared, [], "keys in scripts/debian-packages.txt that package.xml "
                         "does not declare: %s" % undeclared)

    def test_generated_maps_match_their_descriptions(self):
        p = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "generate_maps.py"),
                            "--check"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           universal_newlines=True)
        self.assertEqual(p.returncode, 0, p.stdout)

    def test_generated_urdfs_match_their_generator(self):
        p = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "generate_urdf.py"),
                            "--check"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           universal_newlines=True)
        self.assertEqual(p.returncode, 0, p.stdout)

    def test_core_does_not_include_ros(self):
        ros_include = re.compile(r'#\s*include\s*[<"](ros/|tf2|[a-z_]*_msgs/|[a-z_]*_srvs/|catkin|'
                                 r'whereami/ros/|urdf/|message_filters/|dynamic_reconfigure/|'
                                 r'actionlib/|rosbag/|image_transport/|whereami/[A-Z])')
        offenders = []
        for base in ("include/whereami", "src"):
            for dirpath, _, files in os.walk(os.path.join(ROOT, base)):
                rel = os.path.relpath(dirpath, ROOT)
                if rel.split(os.sep)[-1] in ("ros", "nodes") or "/ros" in rel or "/nodes" in rel:
                    continue
                for name in files:
                    path = os.path.join(dirpath, name)
                    with open(path, errors="replace") as f:
                        for n, line in enumerate(f, 1):
                            if ros_include.search(line):
                                offenders.append("%s:%d" % (os.path.relpath(path, ROOT), n))
        self.assertEqual(offenders, [], "ROS includes in the ROS-free core: %s" % offenders)

class ShippedConfigLint(unittest.TestCase):
    """Every shipped parameter file loads and agrees with the node's built-in defaults."""

    STATIC_MCL = {"initial_pose_x", "initial_pose_y", "initial_pose_a", "initial_cov_xx",
                  "initial_cov_yy", "initial_cov_aa", "use_map_topic", "first_map_only", "seed",
                  "threads"}

    @staticmethod
    def cfg_defaults(path):
        """name -> default of every parameter a dynamic_reconfigure .cfg adds."""
        add = re.compile(r'\.add\("(\w+)",\s*(\w+),\s*\d+,\s*"[^"]*",\s*([^,)]+)')
        out = {}
        with open(path) as f:
            for m in add.finditer(f.read()):
                name, kind, value = m.group(1), m.group(2), m.group(3).strip()
                if kind == "str_t":
                    out[name] = value.strip('"')
                elif kind == "bool_t":
                    out[name] = value == "True"
                elif kind == "int_t":
                    out[name] = int(value)
                else:
                    out[name] = float(value)
        return out

    def test_mcl_yaml_matches_the_reconfigure_defaults(self):
        import yaml
        with open(os.path.join(ROOT, "config", "mcl.yaml")) as f:
            shipped = yaml.safe_load(f)
        cfg = self.cfg_defaults(os.path.join(ROOT, "cfg", "MCL.cfg"))
        self.assertGreater(len(cfg), 40)
        missing = sorted(set(cfg) - set(shipped))
        self.assertEqual(missing, [], "in cfg/MCL.cfg but not config/mcl.yaml: %s" % missing)
        unknown = sorted(set(shipped) - set(cfg) - self.STATIC_MCL)
        self.assertEqual(unknown, [], "in config/mcl.yaml but read by nobody: %s" % unknown)
        differ = sorted(k for k in cfg if isinstance(cfg[k], float)
                        and abs(float(shipped[k]) - cfg[k]) > 1e-9 * max(1.0, abs(cfg[k]))
                        or not isinstance(cfg[k], float) and shipped[k] != cfg[k])
        self.assertEqual(differ, [], "defaults that differ between cfg/MCL.cfg and "
                         "config/mcl.yaml: %s" % differ)

    def test_every_mcl_parameter_is_commented(self):
        with open(os.path.join(ROOT, "config", "mcl.yaml")) as f:
            for n, line in enumerate(f, 1):
                if re.match(r"^\w+:", line) and "#" not in line and not line.split(":")[0].endswith("frame_id"):
                    self.fail("config/mcl.yaml:%d: no comment (meaning, unit): %s" % (n, line.strip()))

    def test_every_ekf_parameter_is_commented(self):
        # (Names and defaults: the gtest EkfShippedConfig, against the node's own table.)
        with open(os.path.join(ROOT, "config", "ekf.yaml")) as f:
            for n, line in enumerate(f, 1):
                if re.match(r"^\w+:", line) and "#" not in line:
                    self.fail("config/ekf.yaml:%d: no comment (meaning, unit): %s" % (n, line.strip()))


if __name__ == "__main__":
    unittest.main()
