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
        ros_include = re.compile(r'#\s*include\s*[<"](ros/|tf2|nav_msgs|sensor_msgs|geometry_msgs|'
                                 r'std_msgs|catkin|whereami/ros/)')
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


if __name__ == "__main__":
    unittest.main()
