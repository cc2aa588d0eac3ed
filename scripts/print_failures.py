#!/usr/bin/python3
"""Print the message and text of every failed or errored case in a tree of xunit files.

colcon test-result shows a rostest failure without its text (rosunit puts the traceback in the
element's body, not its `message`), which leaves a CI log that says only which case failed."""
import os
import sys
import xml.etree.ElementTree as ET


def main(root):
    for folder, _, files in os.walk(root):
        for name in sorted(files):
            if not name.endswith(".xml"):
                continue
            path = os.path.join(folder, name)
            try:
                tree = ET.parse(path)
            except ET.ParseError:
                continue
            for case in tree.iter("testcase"):
                for bad in list(case.findall("failure")) + list(case.findall("error")):
                    text = "\n".join(t for t in (bad.get("message"), bad.text) if t).strip()
                    print("--- %s: %s.%s (%s)" % (name, case.get("classname"), case.get("name"),
                                                 bad.tag))
                    lines = text.splitlines()
                    print("\n".join(lines[-30:]) if lines else "(no text)")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else ".")
