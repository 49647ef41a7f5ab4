#!/usr/bin/env python3
"""rostest: a burst of wrong IMU data in the middle of a simulated flight.
The estimator must notice (not drift on silently), ask the initialiser for a
new state, initialise again and go on publishing an accurate pose."""
import os
import threading
import time
import unittest

import numpy as np
import rosbag
import rospy
import rostest
from std_msgs.msg import Bool

from vio_launch_checks import EstimatorRecorder, ate_rmse


class FaultRecoveryTest(unittest.TestCase):
    def test_recovers_from_an_imu_burst(self):
        rospy.init_node("test_fault_recovery")
        data = rospy.get_param("~data")
        burst = rospy.get_param("~burst_start")  # seconds after the bag's first message
        with rosbag.Bag(rospy.get_param("~fault_bag")) as bag:
            bag_start = bag.get_start_time()
        resets = []
        lock = threading.Lock()

        def on_reset(m):
            with lock:
                resets.append((time.time(), m.data))
        rospy.Subscriber("/td_vio_initializer/reset", Bool, on_reset, queue_size=10)
        rec = EstimatorRecorder()
        self.assertTrue(rec.wait_for_odometry(1, 60.0), "no odometry within 60 s")
        # Quiet for longer than a re-initialisation takes (about 2 s of the half-
        # rate bag), so that the test does not end inside the gap.
        rec.wait_until_quiet(10.0, 150.0)

        t_burst = bag_start + burst
        stamps = np.array([o[0] for o in rec.odometry])
        p = np.array([o[1] for o in rec.odometry])
        self.assertGreater(len(resets), 0, "the estimator never asked for a new initial state")
        # A re-initialisation leaves a gap in the odometry and starts a new
        # world frame: split there and align each part on its own.
        gaps = np.where(np.diff(stamps) > 0.5)[0]
        self.assertGreater(len(gaps), 0, "no re-initialisation gap in the odometry")
        old = np.arange(len(stamps)) <= gaps[0]
        new = np.arange(len(stamps)) > gaps[-1]
        self.assertLess(stamps[gaps[0]], t_burst + 2.0, "the burst went unnoticed for more than 2 s")
        self.assertGreater(old.sum(), 20, "too little odometry before the burst")
        self.assertGreater(new.sum(), 20, "no odometry after re-initialising")
        self.assertGreater(stamps[new][0], t_burst)
        gt = os.path.join(data, "groundtruth.tum")
        ate_old, _ = ate_rmse(stamps[old], p[old], gt)
        ate_new, n = ate_rmse(stamps[new], p[new], gt)
        rospy.loginfo("fault recovery: %d reset requests, last pose of the first run %.2f s after the burst, "
                      "ATE %.4f m (first run, burst included), %.4f m after (%d poses)",
                      len(resets), stamps[gaps[0]] - t_burst, ate_old, ate_new, n)
        # The first run includes what was published while the burst lasted:
        # it may be worse than a clean flight, never wild.
        self.assertLess(ate_old, 0.5)
        self.assertLess(ate_new, 0.10)


if __name__ == "__main__":
    rostest.rosrun("td_vio", "test_fault_recovery", FaultRecoveryTest)
