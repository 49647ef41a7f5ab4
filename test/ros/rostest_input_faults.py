#!/usr/bin/env python3
"""rostest: bad input through euroc.launch (see make_input_fault_bag.py).
Each fault must be named in the log, none may stop the estimate, and the
loop back to the bag's start must restart everything and estimate again."""
import os
import threading
import unittest

import numpy as np
import rospy
import rostest
from rosgraph_msgs.msg import Log

from vio_launch_checks import EstimatorRecorder, ate_rmse


class InputFaultsTest(unittest.TestCase):
    def test_faults_are_named_and_survived(self):
        rospy.init_node("test_input_faults")
        data = rospy.get_param("~data")
        logs = []
        lock = threading.Lock()

        def on_log(m):
            with lock:
                logs.append((m.level, m.name, m.msg))
        rospy.Subscriber("/rosout", Log, on_log, queue_size=1000)
        rec = EstimatorRecorder()
        self.assertTrue(rec.wait_for_odometry(1, 60.0), "no odometry within 60 s")
        # Re-initialising after the loop takes a few seconds without odometry.
        rec.wait_until_quiet(12.0, 150.0)

        def said(level, text):
            with lock:
                return any(lv >= level and text in msg for lv, _, msg in logs)
        expected = [
            (Log.ERROR, "image encoding '16UC1' is not supported"),
            (Log.ERROR, "image is 640x480 but the configuration says 752x480"),
            (Log.WARN, "rejected: duplicate stamp"),
            (Log.WARN, "rejected: NaN or inf"),
            (Log.WARN, "rejected: out of order"),
            (Log.WARN, "IMU time jumped back by"),
            (Log.WARN, "image stream jumped"),
        ]
        for level, text in expected:
            self.assertTrue(said(level, text), "nothing in the log says '%s' (%d messages)" % (text, len(logs)))
        with lock:
            self.assertFalse([m for lv, _, m in logs if lv >= Log.FATAL], "a fatal error was logged")

        # Odometry stamps go back where the bag loops: two passes.
        stamps = np.array([o[0] for o in rec.odometry])
        p = np.array([o[1] for o in rec.odometry])
        back = np.where(np.diff(stamps) < -1.0)[0]
        self.assertEqual(len(back), 1, "expected one jump back in the odometry stamps")
        first, second = slice(0, back[0] + 1), slice(back[0] + 1, None)
        t_first = stamps[first]
        gt = os.path.join(data, "groundtruth.tum")
        ate1, n1 = ate_rmse(t_first, p[first], gt)
        ate2, n2 = ate_rmse(stamps[second], p[second], gt)
        start = t_first.min()
        rospy.loginfo("input faults: first pass %d poses over %.1f s, ATE %.4f m; after the loop %d poses, "
                      "ATE %.4f m", n1, t_first.max() - start, ate1, n2, ate2)
        # The colour images (4-7 s) are tracked as mono, the rejected ones
        # (7-8.5 s) and the IMU faults (9 s) only cost their frames: the
        # first pass goes on to the end of the flight.
        self.assertGreater(t_first.max() - start, 10.0)
        self.assertGreater(n2, 20, "too little odometry after the loop")
        # Clean flight through the launch: 0.007 m; bounds as euroc_launch.test.
        self.assertLess(ate1, 0.05)
        self.assertLess(ate2, 0.05)


if __name__ == "__main__":
    rostest.rosrun("td_vio", "test_input_faults", InputFaultsTest)
