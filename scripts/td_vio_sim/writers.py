"""Outputs: ROS 1 bag (EuRoC topics and types), EuRoC ASL folder, TUM ground
truth, per-frame time offsets and a VINS-Mono configuration."""
import os
import shutil

import cv2
import numpy as np

from . import so3
from .paths import cam0_yaml, imu0_yaml

IMU_TOPIC = "/imu0"
IMAGE_TOPIC = "/cam0/image_raw"
IMU_FRAME = "imu4"      # as in the EuRoC bags
CAM_FRAME = "cam0"


def ros_time(ns):
    import rospy
    ns = int(ns)
    return rospy.Time(ns // 1_000_000_000, ns % 1_000_000_000)


class BagWriter:
    """Streams messages into a bag in time order; IMU samples are queued and
    flushed up to each image stamp, so memory does not grow with the length."""

    def __init__(self, path):
        import rosbag
        from sensor_msgs.msg import Image, Imu
        self._Image, self._Imu = Image, Imu
        self.bag = rosbag.Bag(str(path), "w")
        self.imu_ns = self.imu_gyro = self.imu_acc = None
        self.imu_next = 0
        self.image_seq = 0

    def set_imu(self, imu_ns, gyro, acc, receive_ns=None, index=None):
        """Readings k with stamps imu_ns[k]; message j of the bag is reading
        index[j], received (bag time) at receive_ns[j] (default: every reading
        once, received at its stamp; see imu.bag_order for driver faults)."""
        self.imu_ns, self.imu_gyro, self.imu_acc = imu_ns, gyro, acc
        self.imu_receive_ns = imu_ns if receive_ns is None else receive_ns
        self.imu_index = np.arange(len(imu_ns)) if index is None else index
        self.imu_next = 0

    def _write_imu_until(self, ns):
        n = len(self.imu_index)
        while self.imu_next < n and self.imu_receive_ns[self.imu_next] <= ns:
            k = int(self.imu_index[self.imu_next])
            msg = self._Imu()
            msg.header.seq = k
            msg.header.stamp = ros_time(self.imu_ns[k])
            msg.header.frame_id = IMU_FRAME
            msg.orientation.w = 0.0       # EuRoC bags carry no orientation
            g, a = self.imu_gyro[k], self.imu_acc[k]
            msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = map(float, g)
            msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = map(float, a)
            self.bag.write(IMU_TOPIC, msg, ros_time(self.imu_receive_ns[self.imu_next]))
            self.imu_next += 1

    def write_image(self, stamp_ns, image):
        self._write_imu_until(stamp_ns)
        msg = self._Image()
        msg.header.seq = self.image_seq
        msg.header.stamp = ros_time(stamp_ns)
        msg.header.frame_id = CAM_FRAME
        msg.height, msg.width = image.shape
        msg.encoding = "mono8"
        msg.is_bigendian = 0
        msg.step = image.shape[1]
        msg.data = np.ascontiguousarray(image).tobytes()
        self.bag.write(IMAGE_TOPIC, msg, msg.header.stamp)
        self.image_seq += 1

    def close(self):
        if self.imu_ns is not None:
            self._write_imu_until(np.iinfo(np.int64).max)
        self.bag.close()


class AslWriter:
    """EuRoC ASL layout: mav0/{cam0,imu0,state_groundtruth_estimate0}/..."""

    def __init__(self, root, camera, imu_sensor_yaml=None):
        """imu_sensor_yaml: text of imu0/sensor.yaml (default: EuRoC's ADIS16448)."""
        self.root = os.path.join(str(root), "mav0")
        self.cam_dir = os.path.join(self.root, "cam0")
        os.makedirs(os.path.join(self.cam_dir, "data"), exist_ok=True)
        os.makedirs(os.path.join(self.root, "imu0"), exist_ok=True)
        os.makedirs(os.path.join(self.root, "state_groundtruth_estimate0"), exist_ok=True)
        with open(os.path.join(self.root, "body.yaml"), "w") as f:
            f.write("%YAML:1.0\ncomment: td_vio simulated MAV (EuRoC-like)\n")
        write_cam_sensor_yaml(os.path.join(self.cam_dir, "sensor.yaml"), camera)
        if imu_sensor_yaml is None:
            shutil.copyfile(imu0_yaml(), os.path.join(self.root, "imu0", "sensor.yaml"))
        else:
            with open(os.path.join(self.root, "imu0", "sensor.yaml"), "w") as f:
                f.write(imu_sensor_yaml)
        self.cam_csv = open(os.path.join(self.cam_dir, "data.csv"), "w")
        self.cam_csv.write("#timestamp [ns],filename\n")

    def write_image(self, stamp_ns, image):
        name = "%d.png" % stamp_ns
        # EuRoC's PNGs are stored uncompressed (362 kB each); it is also the
        # fastest encoding
        path = os.path.join(self.cam_dir, "data", name)
        # imwrite reports a failed write (a full disk, say) only by its result:
        # without this check the folder would be finished with missing images.
        if not cv2.imwrite(path, image, [cv2.IMWRITE_PNG_COMPRESSION, 0]):
            raise OSError("could not write %s (disk full or not writable?)" % path)
        self.cam_csv.write("%d,%s\n" % (stamp_ns, name))

    def write_imu(self, imu_ns, gyro, acc):
        with open(os.path.join(self.root, "imu0", "data.csv"), "w") as f:
            f.write("#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
                    "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n")
            for k in range(len(imu_ns)):
                f.write("%d,%s\n" % (imu_ns[k], ",".join(repr(float(x)) for x in
                                                         (*gyro[k], *acc[k]))))

    def write_groundtruth(self, ns, p_w_b, R_w_b, v_w, bias_gyro, bias_acc):
        write_gt_csv(os.path.join(self.root, "state_groundtruth_estimate0", "data.csv"),
                     ns, p_w_b, R_w_b, v_w, bias_gyro, bias_acc)
        with open(os.path.join(self.root, "state_groundtruth_estimate0", "sensor.yaml"), "w") as f:
            f.write("%YAML:1.0\nsensor_type: visual-inertial\n"
                    "comment: td_vio simulator ground truth (exact, from the trajectory spline)\n"
                    "T_BS:\n  cols: 4\n  rows: 4\n  data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0,\n"
                    "         0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]\n")

    def close(self):
        self.cam_csv.close()


def write_cam_sensor_yaml(path, camera):
    T = camera.T_b_c.ravel()
    with open(path, "w") as f:
        f.write("%%YAML:1.0\n# td_vio simulated camera (%s optics)\n"
                "sensor_type: camera\ncomment: td_vio simulator cam0\n\n"
                "T_BS:\n  cols: 4\n  rows: 4\n  data: [%s]\n\n"
                % (camera.description, ", ".join(repr(float(x)) for x in T)))
        f.write("rate_hz: %g\nresolution: [%d, %d]\ncamera_model: pinhole\n"
                "intrinsics: [%r, %r, %r, %r] #fu, fv, cu, cv\n"
                "distortion_model: radial-tangential\ndistortion_coefficients: [%r, %r, %r, %r]\n"
                % (camera.rate_hz, camera.width, camera.height, camera.fx, camera.fy,
                   camera.cx, camera.cy, camera.k1, camera.k2, camera.p1, camera.p2))


def write_gt_csv(path, ns, p_w_b, R_w_b, v_w, bias_gyro, bias_acc):
    q = so3.matrix_to_quat(R_w_b)
    with open(path, "w") as f:
        f.write("#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], "
                "q_RS_y [], q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], "
                "b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], "
                "b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n")
        for k in range(len(ns)):
            vals = (*p_w_b[k], q[k, 3], q[k, 0], q[k, 1], q[k, 2], *v_w[k], *bias_gyro[k], *bias_acc[k])
            f.write("%d,%s\n" % (ns[k], ",".join("%.9f" % x for x in vals)))


def write_tum(path, ns, p_w_b, R_w_b):
    q = so3.matrix_to_quat(R_w_b)
    with open(path, "w") as f:
        f.write("# timestamp(s) tx ty tz qx qy qz qw (body = IMU frame, true times)\n")
        for k in range(len(ns)):
            f.write("%d.%09d %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n"
                    % (ns[k] // 1_000_000_000, ns[k] % 1_000_000_000, *p_w_b[k], *q[k]))


def write_td_csv(path, stamp_ns, first_row_ns, mid_row_ns, td):
    with open(path, "w") as f:
        f.write("#frame,stamp_ns,t_first_row_ns,t_mid_row_ns,td_s\n")
        for i in range(len(stamp_ns)):
            f.write("%d,%d,%d,%d,%.9f\n" % (i, stamp_ns[i], first_row_ns[i], mid_row_ns[i], td[i]))


def _cv_matrix(name, M):
    rows, cols = M.shape
    data = ", ".join("%.12g" % x for x in M.ravel())
    return "%s: !!opencv-matrix\n   rows: %d\n   cols: %d\n   dt: d\n   data: [%s]\n" % (name, rows, cols, data)


# VINS-Mono's EuRoC values (its euroc_config.yaml), as text, so that the
# YAML of every EuRoC-noise scenario reads exactly like VINS-Mono's
EUROC_VINS_NOISE = dict(acc_n=0.08, gyr_n=0.004, acc_w=0.00004, gyr_w=2.0e-6)
_EUROC_VINS_NOISE_TEXT = "acc_n: 0.08\ngyr_n: 0.004\nacc_w: 0.00004\ngyr_w: 2.0e-6\n"
VINS_DEFAULTS = dict(max_cnt=150, min_dist=30, freq=10, F_threshold=1.0, estimate_td=1, td=0.0,
                     **EUROC_VINS_NOISE)


def imu_sensor_yaml_text(noise, imu_cfg, dt=None):
    """ASL imu0/sensor.yaml for a custom noise model: VINS-Mono's per-reading
    std n and bias-derivative std w as the ASL's continuous densities
    (noise density n sqrt(dt), random walk w sqrt(dt))."""
    dt = dt or 1.0 / imu_cfg["rate_hz"]
    sq = np.sqrt(dt)
    return ("%%YAML:1.0\n# td_vio simulated IMU (custom noise model)\nsensor_type: imu\n"
            "comment: td_vio simulator imu0\n\n"
            "T_BS:\n  cols: 4\n  rows: 4\n  data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0,\n"
            "         0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]\n"
            "rate_hz: %g\n\n"
            "gyroscope_noise_density: %.9g\ngyroscope_random_walk: %.9g\n"
            "accelerometer_noise_density: %.9g\naccelerometer_random_walk: %.9g\n"
            % (imu_cfg["rate_hz"], noise["gyr_n"] * sq, noise["gyr_w"] * sq,
               noise["acc_n"] * sq, noise["acc_w"] * sq))


def write_vins_yaml(path, camera, rolling_shutter, readout_time, output_path="~/output/",
                    settings=None):
    """settings: vins keys (max_cnt, min_dist, freq, F_threshold, estimate_td,
    td, acc_n, gyr_n, acc_w, gyr_w); missing ones take VINS_DEFAULTS."""
    v = dict(VINS_DEFAULTS)
    v.update({k: x for k, x in (settings or {}).items() if x is not None})
    R_b_c, p_b_c = camera.T_b_c[:3, :3], camera.T_b_c[:3, 3:4]
    text = "%YAML:1.0\n\n"
    text += "# td_vio simulator: VINS-Mono configuration for this camera\n"
    text += 'imu_topic: "/imu0"\nimage_topic: "/cam0/image_raw"\n'
    text += 'output_path: "%s"\n\n' % output_path
    text += ("model_type: PINHOLE\ncamera_name: camera\nimage_width: %d\nimage_height: %d\n"
             % (camera.width, camera.height))
    text += ("distortion_parameters:\n   k1: %.12g\n   k2: %.12g\n   p1: %.12g\n   p2: %.12g\n"
             % (camera.k1, camera.k2, camera.p1, camera.p2))
    text += ("projection_parameters:\n   fx: %.12g\n   fy: %.12g\n   cx: %.12g\n   cy: %.12g\n\n"
             % (camera.fx, camera.fy, camera.cx, camera.cy))
    source = "EuRoC cam0 T_BS" if camera.description == "EuRoC cam0" else "scenario camera.T_b_c"
    text += "# camera to IMU: R_b_c, p_b_c (%s)\nestimate_extrinsic: 0\n" % source
    text += _cv_matrix("extrinsicRotation", R_b_c)
    text += _cv_matrix("extrinsicTranslation", p_b_c)
    noise = {k: float(v[k]) for k in EUROC_VINS_NOISE}
    noise_text = (_EUROC_VINS_NOISE_TEXT if noise == EUROC_VINS_NOISE else
                  "".join("%s: %.9g\n" % (k, noise[k]) for k in ("acc_n", "gyr_n", "acc_w", "gyr_w")))
    text += ("\nmax_cnt: %d\nmin_dist: %d\nfreq: %d\nF_threshold: %r\nshow_track: 1\n"
             "equalize: 1\nfisheye: 0\n\n"
             "max_solver_time: 0.04\nmax_num_iterations: 8\nkeyframe_parallax: 10.0\n\n"
             "%sg_norm: 9.81\n\n"
             "loop_closure: 0\nload_previous_pose_graph: 0\nfast_relocalization: 0\n"
             'pose_graph_save_path: "%spose_graph/"\nsave_image: 0\n\n'
             "estimate_td: %d\ntd: %r\n\n"
             "rolling_shutter: %d\nrolling_shutter_tr: %.6g\n\n"
             "visualize_imu_forward: 0\nvisualize_camera_size: 0.4\n"
             % (int(v["max_cnt"]), int(v["min_dist"]), int(v["freq"]), float(v["F_threshold"]),
                noise_text, output_path, int(v["estimate_td"]), float(v["td"]),
                1 if rolling_shutter else 0, readout_time if rolling_shutter else 0))
    with open(path, "w") as f:
        f.write(text)
