#!/usr/bin/python3
"""Repeated trials of the MCL node in the world (see mcl_trials.test): ~trials global
localisations and ~trials kidnappings from seeded random poses on the driven loop. The issue's
bar: localised (0.25 m / 0.15 rad held 2 s) within 30 s (global) and 20 s (kidnapped) of sim
time in at least 9 of 10 trials."""
import random
import sys

import rospy
import rostest

from sim_helpers import pose_of
from test_mcl import MclFixture, without_kidnap_cases


class MclTrials(MclFixture):
    def trials(self):
        return int(rospy.get_param("~trials", 10))

    def test_1_global_localization(self):
        ok, times = 0, []
        for k in range(self.trials()):
            rng = random.Random(100 + k)
            self.teleport_to(self.loop_point(rng.random()))
            n = self.status.count()
            self.global_localization()
            self.status.wait_for(lambda m: len(m) > n, "the status after global localisation")
            took = self.drive_until_localised(30.0)
            times.append(took)
            ok += took is not None and took <= 30.0
        rospy.loginfo("global localisation: %d / %d, times %s", ok, len(times), times)
        self.assertGreaterEqual(ok, 0.9 * len(times), "localised in %d of %d: %s" % (ok, len(times), times))

    def test_2_kidnapped(self):
        ok, times = 0, []
        for k in range(self.trials()):
            rng = random.Random(200 + k)
            n, _ = self.set_pose_to_truth()
            self.status.wait_for(lambda m: len(m) > n, "the status after the initial pose")
            self.driver.nearest_start()
            self.driver.drive(3.0)
            self.teleport_to(self.kidnap_target(rng))
            took = self.drive_until_localised(20.0)
            times.append(took)
            ok += took is not None and took <= 20.0
        rospy.loginfo("kidnapped: %d / %d, times %s", ok, len(times), times)
        self.assertGreaterEqual(ok, 0.9 * len(times), "recovered in %d of %d: %s" % (ok, len(times), times))


if __name__ == "__main__":
    rostest.rosrun("whereami", "test_mcl_trials", without_kidnap_cases(MclTrials, sys.argv),
                   sys.argv)
