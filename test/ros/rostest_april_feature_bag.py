#!/usr/bin/env python3
"""rostest: euroc.launch, unchanged, on the real April feature bag, whose
features come from another front end (VINS-Mono's PointCloud on
/feature_tracker/feature) and which holds no images. The estimator and the
initialiser must take the PointCloud on their own (~feature_source); poses, TF and
the ATE must come out as the offline runner's do on the same bag (td_vio_run:
first estimate 2.50 s after the first image, ATE 0.012 m, coverage 0.948)."""
import os
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros

from vio_launch_checks import EstimatorRecorder, ate_rmse


class AprilFeatureBagTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_april_feature_bag")
        cls.gt = rospy.get_param("~ground_truth")
        cls.out = rospy.get_param("~output_path")
        cls.rec = EstimatorRecorder()
        cls.tf_buffer = tf2_ros.Buffer(cache_time=rospy.Duration(120.0))
        cls.tf_listener = tf2_ros.TransformListener(cls.tf_buffer)
        # The bag is 71.7 s, played at half rate; the offline runner's first
        # estimate comes 2.5 s in, and the bag has 1.1 s without features.
        cls.started = cls.rec.wait_for_odometry(1, 60.0)
        cls.rec.wait_until_quiet(8.0, 300.0)

    def test_both_nodelets_read_the_point_cloud(self):
        for node in ("/td_vio_initializer", "/vins_estimator"):
            self.assertEqual(rospy.get_param(node + "/feature_source", ""), "/feature_tracker/feature", node)

    def test_poses_cover_the_bag(self):
        self.assertTrue(self.started, "no odometry within 60 s")
        stamps = np.array([o[0] for o in self.rec.odometry])
        # 20 Hz over 68 s in the offline run (1318 poses): most of them live.
        self.assertGreater(len(stamps), 1100)
        self.assertGreater(stamps[-1] - stamps[0], 60.0)

    def test_tf_at_the_odometry_stamps(self):
        checked = 0
        for _, p, _, _, _, stamp in self.rec.odometry[::50]:
            t = self.tf_buffer.lookup_transform("world", "body", stamp, rospy.Duration(1.0))
            tr = t.transform.translation
            np.testing.assert_allclose([tr.x, tr.y, tr.z], p, atol=1e-9)
            checked += 1
        self.assertGreater(checked, 20)

    def test_ate_near_the_offline_runner(self):
        stamps = np.array([o[0] for o in self.rec.odometry])
        p = np.array([o[1] for o in self.rec.odometry])
        ate, n = ate_rmse(stamps, p, self.gt)
        rospy.loginfo("April feature bag through euroc.launch: ATE %.4f m over %d poses", ate, n)
        self.assertGreater(n, 1100)
        self.assertLess(ate, 0.02)

    def test_vins_result_file(self):
        rows = [l for l in open(os.path.join(self.out, "vins_result_no_loop.csv")) if l.strip()]
        self.assertGreater(len(rows), 1100)


if __name__ == "__main__":
    rostest.rosrun("td_vio", "test_april_feature_bag", AprilFeatureBagTest)
