"""scripts/whereami's own option checks: a wrong option, number or target is one line naming
it and a non-zero exit, before anything is installed, built or run."""
import os
import subprocess
import unittest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
WHEREAMI = os.path.join(ROOT, "scripts", "whereami")


def run(*args):
    env = dict(os.environ)
    env.pop("SUDO_USER", None)
    p = subprocess.run([WHEREAMI] + list(args), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       text=True, timeout=60, env=env)
    return p.returncode, p.stderr.strip().splitlines()


class Usage(unittest.TestCase):
    def refused(self, words, *args):
        rc, lines = run(*args)
        self.assertNotEqual(rc, 0, lines)
        self.assertEqual(len(lines), 1, lines)
        self.assertIn(words, lines[0])

    def test_unknown_test_option(self):
        self.refused("unknown option '--bogus'", "test", "--bogus")

    def test_fuzz_seconds_and_jobs_must_be_positive_whole_numbers(self):
        self.refused("--seconds must be a positive whole number, not '0'", "fuzz", "--seconds", "0")
        self.refused("--jobs must be a positive whole number, not 'two'", "fuzz", "--jobs", "two")

    def test_unknown_fuzz_target(self):
        self.refused("unknown target 'nothing'", "fuzz", "nothing")

    def test_unknown_verb(self):
        rc, lines = run("frobnicate")
        self.assertNotEqual(rc, 0)
        self.assertIn("unknown verb 'frobnicate'", lines[-1])


if __name__ == "__main__":
    unittest.main()
