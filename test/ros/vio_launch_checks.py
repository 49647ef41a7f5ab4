"""Shared pieces of td_vio's launch tests: recording the estimator's output,
ground truth, and the ATE of the recorded path (SE(3) Umeyama alignment)."""
import threading
import time

import cv2
import numpy as np
import rospy
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Image, PointCloud
from visualization_msgs.msg import Marker

from td_vio.msg import TimeOffsetStamped


def read_tum(path):
    rows = [l.split() for l in open(path) if l.strip() and not l.startswith("#")]
    a = np.array(rows, dtype=float)
    return a[:, 0], a[:, 1:4]


def ate_rmse(stamps, p_est, gt_path):
    """RMSE after SE(3) alignment of the estimated positions with ground truth
    interpolated at the same stamps (both in the IMU clock)."""
    t_gt, p_gt = read_tum(gt_path)
    inside = (stamps >= t_gt[0]) & (stamps <= t_gt[-1])
    est = p_est[inside]
    ref = np.stack([np.interp(stamps[inside], t_gt, p_gt[:, i]) for i in range(3)], axis=1)
    mu_e, mu_r = est.mean(0), ref.mean(0)
    U, _, Vt = np.linalg.svd((ref - mu_r).T @ (est - mu_e))
    S = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    R = U @ S @ Vt
    aligned = (R @ (est - mu_e).T).T + mu_r
    return float(np.sqrt(((aligned - ref) ** 2).sum(1).mean())), int(inside.sum())


def read_vins_yaml(path):
    """The keys of a VINS-Mono YAML the launch tests compare with: topics, image
    size and the extrinsic (R_b_c, p_b_c)."""
    fs = cv2.FileStorage(path, cv2.FILE_STORAGE_READ)
    try:
        return {"image_topic": fs.getNode("image_topic").string(), "imu_topic": fs.getNode("imu_topic").string(),
                "image_width": int(fs.getNode("image_width").real()),
                "image_height": int(fs.getNode("image_height").real()),
                "extrinsicRotation": fs.getNode("extrinsicRotation").mat(),
                "extrinsicTranslation": fs.getNode("extrinsicTranslation").mat().reshape(3)}
    finally:
        fs.release()


def rotation(q):
    """Rotation matrix of a geometry_msgs quaternion."""
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


class PoseGraphProbe:
    """Subscribes as VINS-Mono's pose_graph does: keyframe poses and points,
    the extrinsic and the image topic, keyed by stamp [ns]."""

    def __init__(self, image_topic):
        self.lock = threading.Lock()
        self.poses = []         # (stamp, p_w_b, R_w_b)
        self.points = {}        # stamp -> (world points, channel values)
        self.image_stamps = []
        self.extrinsic = None   # (p_b_c, R_b_c)
        self.subs = [
            rospy.Subscriber("/vins_estimator/keyframe_pose", Odometry, self._pose, queue_size=1000),
            rospy.Subscriber("/vins_estimator/keyframe_point", PointCloud, self._points, queue_size=1000),
            rospy.Subscriber("/vins_estimator/extrinsic", Odometry, self._extrinsic, queue_size=10),
            rospy.Subscriber(image_topic, Image, self._image, queue_size=1000, buff_size=2 ** 24),
        ]

    def _pose(self, m):
        p = m.pose.pose.position
        with self.lock:
            self.poses.append((m.header.stamp.to_nsec(), np.array([p.x, p.y, p.z]), rotation(m.pose.pose.orientation)))

    def _points(self, m):
        with self.lock:
            self.points[m.header.stamp.to_nsec()] = ([np.array([p.x, p.y, p.z]) for p in m.points],
                                                     [list(c.values) for c in m.channels])

    def _extrinsic(self, m):
        p = m.pose.pose.position
        with self.lock:
            self.extrinsic = (np.array([p.x, p.y, p.z]), rotation(m.pose.pose.orientation))

    def _image(self, m):
        with self.lock:
            self.image_stamps.append(m.header.stamp.to_nsec())


class EstimatorRecorder:
    """Everything the estimator publishes that the tests look at."""

    def __init__(self):
        self.lock = threading.Lock()
        self.odometry = []      # (stamp [s], position, quaternion xyzw, child frame, frame, rospy.Time)
        self.td = []            # (image stamp, td)
        self.key_poses = []     # (receive time, number of window poses)
        self.counts = {}
        self.subs = [
            rospy.Subscriber("/vins_estimator/odometry", Odometry, self._odom, queue_size=1000),
            rospy.Subscriber("/vins_estimator/td", TimeOffsetStamped, self._td, queue_size=1000),
            rospy.Subscriber("/vins_estimator/key_poses", Marker, self._key_poses, queue_size=1000),
        ]

    def count(self, topic, cls):
        self.counts[topic] = 0

        def cb(_msg):
            with self.lock:
                self.counts[topic] += 1
        self.subs.append(rospy.Subscriber(topic, cls, cb, queue_size=1000))

    def _odom(self, m):
        p, q = m.pose.pose.position, m.pose.pose.orientation
        with self.lock:
            self.odometry.append((m.header.stamp.to_sec(), np.array([p.x, p.y, p.z]),
                                  np.array([q.x, q.y, q.z, q.w]), m.child_frame_id, m.header.frame_id,
                                  m.header.stamp))

    def _td(self, m):
        with self.lock:
            self.td.append((m.header.stamp.to_sec(), m.td))

    def _key_poses(self, m):
        with self.lock:
            self.key_poses.append((time.time(), len(m.points)))

    def wait_for_odometry(self, n, timeout):
        end = time.time() + timeout
        while time.time() < end and not rospy.is_shutdown():
            with self.lock:
                if len(self.odometry) >= n:
                    return True
            time.sleep(0.1)
        return False

    def wait_until_quiet(self, quiet_s, timeout):
        """Until no odometry arrived for quiet_s seconds (the bag ended)."""
        end = time.time() + timeout
        last_n, last_change = -1, time.time()
        while time.time() < end and not rospy.is_shutdown():
            with self.lock:
                n = len(self.odometry)
            if n != last_n:
                last_n, last_change = n, time.time()
            elif n > 0 and time.time() - last_change > quiet_s:
                return
            time.sleep(0.2)
