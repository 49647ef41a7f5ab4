#!/usr/bin/env python3
"""rostest: dynamic_reconfigure of the running estimator. Mid-run the window
shrinks from 8 + 3 to 4 + 2 frames and grows back; the window poses follow on
the next frames and the estimator goes on without a reset."""
import os
import time
import unittest

import numpy as np
import rospy
import rostest
from dynamic_reconfigure.client import Client

from vio_launch_checks import EstimatorRecorder, ate_rmse


class ReconfigureTest(unittest.TestCase):
    def test_window_sizes_change_while_running(self):
        rospy.init_node("test_reconfigure")
        data = rospy.get_param("~data")
        rec = EstimatorRecorder()
        self.assertTrue(rec.wait_for_odometry(15, 60.0), "no odometry within 60 s")
        client = Client("/vins_estimator", timeout=10.0)
        self.assertEqual(client.get_configuration(timeout=5.0)["num_keyframes"], 8)

        # Shrink: the excess keyframes are marginalised on the next frame.
        client.update_configuration({"num_keyframes": 4, "num_recent_frames": 2})
        shrunk_at = time.time()
        n0 = len(rec.odometry)
        self.assertTrue(rec.wait_for_odometry(n0 + 30, 30.0), "estimator stopped after shrinking")
        after = [n for t, n in rec.key_poses if t > shrunk_at + 0.5]
        self.assertGreater(len(after), 10)
        self.assertLessEqual(max(after), 6)

        # Grow back: the window fills again as frames arrive.
        client.update_configuration({"num_keyframes": 8, "num_recent_frames": 3})
        grown_at = time.time()
        rec.wait_until_quiet(4.0, 60.0)
        grown = [n for t, n in rec.key_poses if t > grown_at]
        self.assertGreater(len(grown), 10)
        self.assertGreater(max(grown), 6)
        self.assertLessEqual(max(grown), 11)

        # One run throughout: stamps only increase, and the path stays accurate
        # (the estimator's bound on simulated 20 s flights, as in euroc_launch.test).
        stamps = np.array([o[0] for o in rec.odometry])
        self.assertTrue(np.all(np.diff(stamps) > 0))
        ate, n = ate_rmse(stamps, np.array([o[1] for o in rec.odometry]), os.path.join(data, "groundtruth.tum"))
        rospy.loginfo("ATE with the window changed mid-run: %.4f m over %d poses", ate, n)
        self.assertLess(ate, 0.10)


if __name__ == "__main__":
    rostest.rosrun("td_vio", "test_reconfigure", ReconfigureTest)
