#!/usr/bin/python3
"""rostest in the hard office (hard.test): the robot drives the loop for five minutes of sim
time by ground truth, through people walking past, unmapped furniture, lost and spurious laser
returns and bursts of wheel slip. The MCL, tracking from the true pose, must keep its position
RMSE <= 0.10 m and never be more than 0.5 m off; the EKF beside it, whenever it is more than
0.5 m off, must say so (status `lost`), not report a wrong pose as `tracking`."""
import math
import sys

import rospy
import rostest
from whereami.msg import LocaliserStatus

from sim_helpers import Recorder
from test_mcl import MclFixture

DRIVE_S = 300.0
RMSE_MAX, WORST_MAX = 0.10, 0.5
EKF_WRONG = 0.5  # m: an EKF this far off must not say it is tracking


class HardOfficeTest(MclFixture):
    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.ekf_status = Recorder("ekf/status", LocaliserStatus)

    def test_1_mcl_tracks_and_the_ekf_says_when_it_is_lost(self):
        n0 = self.ekf_status.count()
        rmse, rmse_yaw, worst = self.track(DRIVE_S)
        with self.ekf_status.cond:
            ekf = list(self.ekf_status.msgs[n0:])
        wrong, lost, worst_tracking = [], 0, 0.0
        for m in ekf:
            x, y, _ = self.truth_at(m.header.stamp)
            e = math.hypot(m.pose.x - x, m.pose.y - y)
            if not m.converged:
                lost += 1
            else:
                worst_tracking = max(worst_tracking, e)
                if e > EKF_WRONG:
                    wrong.append("t %.1f: %.2f m off, '%s'" % (m.header.stamp.to_sec(), e, m.state))
        rospy.loginfo("hard office: MCL RMSE %.3f m / %.3f rad, worst %.3f m over %.0f s; EKF "
                      "%d updates, %d lost, worst while tracking %.3f m", rmse, rmse_yaw, worst,
                      DRIVE_S, len(ekf), lost, worst_tracking)
        self.assertLessEqual(rmse, RMSE_MAX, "MCL position RMSE %.3f m (worst %.3f m)"
                             % (rmse, worst))
        self.assertLessEqual(worst, WORST_MAX, "MCL worst error %.3f m" % worst)
        self.assertGreater(len(ekf), 100, "the EKF beside it kept publishing its status")
        self.assertEqual(wrong, [], "the EKF reported a wrong pose as tracking: %s"
                         % "; ".join(wrong[:5]))


if __name__ == "__main__":
    rostest.rosrun("whereami", "test_hard", HardOfficeTest, sys.argv)
