#!/usr/bin/env python3
"""rostest: the full td_vio graph (euroc.launch) on a simulated 20 s EuRoC-like
bag with a +60 ms camera-IMU offset, played by rosbag play. Checks that
odometry arrives, TF resolves at the corrected stamps t_k + td_k and matches
the odometry, the recorded path's ATE is within the estimator's bounds, td is
found, the other VINS-Mono topics arrive, vins_result_no_loop.csv parses, and the
features and initial state pass between the nodelets without copies, and what
VINS-Mono's pose_graph reads (keyframe_pose, keyframe_point, extrinsic, the
image topic) holds its contract. With
~plain_nodes (euroc.launch use_nodelets:=false) the same graph runs as three
processes, which is checked instead of the copies."""
import os
import unittest
from xmlrpc.client import ServerProxy

import numpy as np
import rosgraph
import rosnode
import rospy
import rostest
import tf2_ros
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import PointCloud
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from vio_launch_checks import EstimatorRecorder, PoseGraphProbe, ate_rmse, read_vins_yaml


class EurocLaunchTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_euroc_launch")
        cls.data = rospy.get_param("~data")
        cls.out = rospy.get_param("~output_path")
        cls.true_td = rospy.get_param("~true_td")
        cls.plain_nodes = rospy.get_param("~plain_nodes", False)
        cls.rec = EstimatorRecorder()
        cls.config = read_vins_yaml(os.path.join(cls.data, "vins_config.yaml"))
        cls.pose_graph = PoseGraphProbe(cls.config["image_topic"])
        for topic, cls_ in [("/vins_estimator/imu_propagate", Odometry), ("/vins_estimator/path", Path),
                            ("/vins_estimator/camera_pose", Odometry),
                            ("/vins_estimator/camera_pose_visual", MarkerArray),
                            ("/vins_estimator/point_cloud", PointCloud), ("/vins_estimator/keyframe_pose", Odometry),
                            ("/vins_estimator/keyframe_point", PointCloud), ("/vins_estimator/extrinsic", Odometry),
                            ("/feature_tracker/feature", PointCloud)]:
            cls.rec.count(topic, cls_)
        cls.addresses = {}
        cls.address_subs = [rospy.Subscriber("/%s/address" % probe, String, cls._address, callback_args=probe,
                                             queue_size=1000)
                            for probe in ("frame_probe_a", "frame_probe_b", "state_probe_a", "state_probe_b")]
        cls.tf_buffer = tf2_ros.Buffer(cache_time=rospy.Duration(60.0))
        cls.tf_listener = tf2_ros.TransformListener(cls.tf_buffer)
        # The bag is 20.5 s; the graph initialises after take-off, a few seconds in.
        cls.started = cls.rec.wait_for_odometry(1, 60.0)
        cls.rec.wait_until_quiet(4.0, 90.0)

    @classmethod
    def _address(cls, msg, probe):
        stamp, address, _ = msg.data.split()
        cls.addresses.setdefault(probe, {})[stamp] = address

    def test_graph_layout(self):
        if self.plain_nodes:
            # Three processes, none of them the test's.
            pids = {}
            for node in ("/feature_tracker", "/td_vio_initializer", "/vins_estimator"):
                api = rosnode.get_api_uri(rosgraph.Master(rospy.get_name()), node)
                self.assertTrue(api, node + " is not running")
                code, _, pid = ServerProxy(api).getPid(rospy.get_name())
                self.assertEqual(code, 1, node)
                pids[node] = pid
            self.assertEqual(len(set(pids.values())), 3, pids)
            self.assertNotIn(os.getpid(), pids.values())
            self.assertEqual(self.addresses, {})  # no manager, no probes
            return
        # Features and the initial state reach every nodelet of the manager as one object.
        for a, b in (("frame_probe_a", "frame_probe_b"), ("state_probe_a", "state_probe_b")):
            got_a, got_b = self.addresses.get(a, {}), self.addresses.get(b, {})
            common = set(got_a) & set(got_b)
            self.assertGreater(len(common), 0, a + " / " + b + ": nothing received")
            for stamp in common:
                self.assertEqual(got_a[stamp], got_b[stamp], "%s copied at %s" % (a, stamp))
        self.assertGreater(len(self.addresses["frame_probe_a"]), 150)

    def test_pose_graph_contract(self):
        # VINS-Mono's pose_graph pairs each keyframe_pose with the image and the
        # keyframe_point of the same stamp, reads channel i of the points as
        # (normalised x, y, pixel u, v, feature id) and places the camera with
        # the extrinsic.
        g = self.pose_graph
        with g.lock:
            poses, points, images, extrinsic = list(g.poses), dict(g.points), set(g.image_stamps), g.extrinsic
        self.assertGreater(len(poses), 10)
        self.assertIsNotNone(extrinsic, "/vins_estimator/extrinsic never arrived")
        p_b_c, R_b_c = extrinsic
        np.testing.assert_allclose(p_b_c, self.config["extrinsicTranslation"], atol=1e-6)
        np.testing.assert_allclose(R_b_c, self.config["extrinsicRotation"], atol=1e-6)
        width, height = self.config["image_width"], self.config["image_height"]
        errors = []
        with_points = 0
        # A keyframe from before the probe's first image cannot be paired: on a
        # busy machine the probe connects after the bag's first images.
        self.assertTrue(images, "no image reached the probe")
        poses = [p for p in poses if p[0] >= min(images)]
        self.assertGreater(len(poses), 10)
        for stamp, p_w_b, R_w_b in poses:
            self.assertIn(stamp, images, "keyframe_pose at %d ns: no image with that stamp (nearest %+d ns away)"
                          % (stamp, min((i - stamp for i in images), key=abs)))
            self.assertIn(stamp, points, "keyframe_pose at %d ns: no keyframe_point with that stamp" % stamp)
            p_w_f, channels = points[stamp]
            with_points += len(p_w_f) > 0  # none at rest, before anything is triangulated
            self.assertEqual(len(channels), len(p_w_f))
            R_w_c, p_w_c = R_w_b @ R_b_c, p_w_b + R_w_b @ p_b_c
            for p, values in zip(p_w_f, channels):
                self.assertEqual(len(values), 5)
                x, y, u, v, feature_id = values
                self.assertEqual(feature_id, round(feature_id))
                self.assertTrue(0 <= u < width and 0 <= v < height, (u, v))
                p_c = R_w_c.T @ (p - p_w_c)
                self.assertGreater(p_c[2], 0.0)
                errors.append(np.hypot(p_c[0] / p_c[2] - x, p_c[1] / p_c[2] - y))
        self.assertGreater(with_points, 0.8 * len(poses))
        rospy.loginfo("pose graph contract: %d keyframes (%d with points), reprojection median %.5f, p90 %.5f",
                      len(poses), with_points, np.median(errors), np.percentile(errors, 90))
        # The point seen from the keyframe's pose lands on its observation: the
        # pose is the one at the image's capture (t_k + td_k). Measured median
        # 0.00022 (0.1 px on the 460 px focal), p90 0.0007; a pose 60 ms off
        # would miss by about the rotation over 60 ms, on this flight 0.017 rad
        # (median; 0.006-0.033 from p10 to p90 of the ground truth).
        self.assertLess(np.median(errors), 0.002)

    def test_features_from_the_own_tracker(self):
        # The tracker's PointCloud on /feature_tracker/feature is the same frames
        # again: the nodes must keep to feature_frame and not read it twice.
        for node in ("/td_vio_initializer", "/vins_estimator"):
            self.assertEqual(rospy.get_param(node + "/feature_source", ""), "/feature_tracker/feature_frame", node)
        self.assertGreater(self.rec.counts["/feature_tracker/feature"], 0)

    def test_odometry_arrives(self):
        self.assertTrue(self.started, "no odometry within 60 s")
        # 10 Hz frames after initialisation (about 5 s into the 20 s bag).
        self.assertGreater(len(self.rec.odometry), 100)
        for _, _, _, child, frame, _ in self.rec.odometry:
            self.assertEqual(frame, "world")
            self.assertEqual(child, "body")

    def test_stamps_are_corrected_times(self):
        # Every td message (stamped t_k) has an odometry at t_k + td_k.
        odom_stamps = np.array([o[0] for o in self.rec.odometry])
        self.assertGreater(len(self.rec.td), 100)
        for t_k, td in self.rec.td:
            self.assertLess(np.min(np.abs(odom_stamps - (t_k + td))), 1e-6, "no odometry at t_k + td_k")
        # The offset itself: the simulated +60 ms, within 5 ms after 10 s
        # (the estimator's regression bound: td RMS < 5 ms after 10 s).
        t0 = self.rec.td[0][0]
        late = np.array([td for t, td in self.rec.td if t > t0 + 10.0 - 5.0])
        self.assertGreater(len(late), 20)
        self.assertLess(np.sqrt(np.mean((late - self.true_td) ** 2)), 0.005)

    def test_tf_at_corrected_stamps(self):
        checked = 0
        for _, p, q, _, _, stamp in self.rec.odometry[::10]:
            t = self.tf_buffer.lookup_transform("world", "body", stamp, rospy.Duration(1.0))
            self.assertEqual(t.header.stamp, stamp)
            tr, rot = t.transform.translation, t.transform.rotation
            np.testing.assert_allclose([tr.x, tr.y, tr.z], p, atol=1e-9)
            np.testing.assert_allclose(abs(np.dot([rot.x, rot.y, rot.z, rot.w], q)), 1.0, atol=1e-9)
            self.tf_buffer.lookup_transform("world", "camera", stamp, rospy.Duration(1.0))
            checked += 1
        self.assertGreater(checked, 10)

    def test_path_ate(self):
        stamps = np.array([o[0] for o in self.rec.odometry])
        p = np.array([o[1] for o in self.rec.odometry])
        ate, n = ate_rmse(stamps, p, os.path.join(self.data, "groundtruth.tum"))
        rospy.loginfo("ATE of the recorded path: %.4f m over %d poses", ate, n)
        # The offline estimator's regression bound on the simulated 20 s flights
        # (measured 0.004-0.006 m); message timing does not change the result.
        self.assertGreater(n, 100)
        self.assertLess(ate, 0.10)

    def test_other_topics_arrive(self):
        for topic, n in self.rec.counts.items():
            self.assertGreater(n, 0, topic + " never arrived")
        # IMU rate between frames: many more than odometry.
        self.assertGreater(self.rec.counts["/vins_estimator/imu_propagate"], 5 * len(self.rec.odometry))

    def test_vins_result_file(self):
        path = os.path.join(self.out, "vins_result_no_loop.csv")
        rows = [l.rstrip("\n") for l in open(path) if l.strip()]
        self.assertGreater(len(rows), 100)
        odom_ns = {round(o[0] * 1e9) for o in self.rec.odometry}
        matched = 0
        for r in rows:
            fields = r.split(",")
            self.assertEqual(len(fields), 12, r)  # 11 values and the trailing comma
            self.assertEqual(fields[-1], "")
            values = [float(f) for f in fields[:-1]]
            self.assertTrue(all(np.isfinite(values)))
            self.assertAlmostEqual(np.linalg.norm(values[4:8]), 1.0, delta=1e-4)
            matched += any(abs(int(fields[0]) - t) <= 1000 for t in odom_ns)
        self.assertGreater(matched, 0.95 * len(rows))


if __name__ == "__main__":
    rostest.rosrun("td_vio", "test_euroc_launch", EurocLaunchTest)
