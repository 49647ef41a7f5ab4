"""Bag, ASL folder, ground truth, td and VINS-Mono outputs agree with each other
and with what was asked; the command line is deterministic for a seed."""
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from td_vio_sim import simulate, so3

REPO = Path(__file__).resolve().parents[2]
CLI = REPO / "scripts" / "td_vio_simulate"
TR = 0.03


@pytest.fixture(scope="module")
def rolling_run(tmp_path_factory):
    """2.6 s of a V1_02 window: rolling shutter, sinusoidal td with jitter."""
    from td_vio_sim import scenario
    sc = scenario.validate({
        "name": "outputs_test",
        "trajectory": {"type": "euroc", "sequence": "V1_02_medium", "start": 30.0, "duration": 2.6},
        "camera": {"shutter": "rolling", "readout_time": TR},
        "td": {"profile": "sinusoid", "mean": 0.04, "amplitude": 0.025, "period": 1.5,
               "jitter": 0.001},
    }, "<test>")
    out = tmp_path_factory.mktemp("sim")
    sim, info = simulate.run(sc, 7, str(out), progress=False)
    return sim, info, out


def read_bag(path):
    import rosbag
    images, imus = [], []
    with rosbag.Bag(str(path)) as bag:
        for topic, msg, t in bag.read_messages():
            ns = msg.header.stamp.to_nsec()
            assert t.to_nsec() == ns            # bag time = header stamp, as in EuRoC
            if topic == "/cam0/image_raw":
                assert msg.encoding == "mono8" and msg.step == msg.width
                img = np.frombuffer(msg.data, np.uint8).reshape(msg.height, msg.width)
                images.append((ns, img))
            else:
                assert msg.header.frame_id == "imu4"
                imus.append((ns, [msg.angular_velocity.x, msg.angular_velocity.y,
                                  msg.angular_velocity.z, msg.linear_acceleration.x,
                                  msg.linear_acceleration.y, msg.linear_acceleration.z]))
    return images, imus


def test_rosbag_info_shows_euroc_topics_and_types(rolling_run):
    sim, info, out = rolling_run
    res = subprocess.run(["rosbag", "info", "--yaml", str(out / "sim.bag")],
                         capture_output=True, text=True, check=True)
    meta = yaml.safe_load(res.stdout)
    topics = {t["topic"]: (t["type"], t["messages"]) for t in meta["topics"]}
    assert topics == {"/cam0/image_raw": ("sensor_msgs/Image", info["frames"]),
                      "/imu0": ("sensor_msgs/Imu", info["imu_samples"])}
    assert meta["compression"] == "none"


def test_bag_and_asl_hold_the_same_samples(rolling_run):
    sim, info, out = rolling_run
    images, imus = read_bag(out / "sim.bag")
    mav0 = out / "mav0"
    cam_csv = np.loadtxt(mav0 / "cam0" / "data.csv", delimiter=",", dtype=str, skiprows=1)
    assert len(images) == len(cam_csv) == info["frames"] > 30
    for (ns, img), (stamp, name) in zip(images, cam_csv):
        assert int(stamp) == ns and name == "%d.png" % ns
        png = cv2.imread(str(mav0 / "cam0" / "data" / name), cv2.IMREAD_UNCHANGED)
        assert png.dtype == np.uint8 and png.shape == (480, 752)
        np.testing.assert_array_equal(png, img)
    # stamps in the bag are time ordered across topics
    imu_csv = np.loadtxt(mav0 / "imu0" / "data.csv", delimiter=",", skiprows=1)
    imu_ns = np.loadtxt(mav0 / "imu0" / "data.csv", delimiter=",", skiprows=1, usecols=0, dtype=np.int64)
    assert [ns for ns, _ in imus] == imu_ns.tolist()
    # the CSV holds the float64 values exactly (repr), like the bag
    np.testing.assert_array_equal(np.array([v for _, v in imus]), imu_csv[:, 1:])
    assert np.all(np.diff(imu_ns) == 5_000_000)                  # 200 Hz
    # images are real renderings: textured, not blank, and they change
    assert all(img.std() > 15 for _, img in images)
    assert np.abs(images[0][1].astype(int) - images[-1][1].astype(int)).mean() > 5


def test_stamps_carry_the_requested_td_profile(rolling_run):
    sim, info, out = rolling_run
    td = np.loadtxt(out / "td.csv", delimiter=",", skiprows=1, dtype=np.float64)
    ints = np.loadtxt(out / "td.csv", delimiter=",", skiprows=1, usecols=(1, 2, 3), dtype=np.int64)
    stamp, first, mid = ints[:, 0], ints[:, 1], ints[:, 2]
    images, _ = read_bag(out / "sim.bag")
    assert [ns for ns, _ in images] == stamp.tolist()
    # recorded stamp = true capture time - td (so the correct estimate is +td)
    np.testing.assert_array_equal(stamp, first - np.round(td[:, 4] * 1e9).astype(np.int64))
    assert np.all(np.diff(first) == 50_000_000)                  # 20 Hz true grid
    np.testing.assert_array_equal(mid - first, int(TR / 2 * 1e9))  # row H/2 at t0 + tr/2
    t = (first - first[0]) * 1e-9
    residual = td[:, 4] - (0.04 + 0.025 * np.sin(2 * np.pi * t / 1.5))
    # what is left is the 1 ms jitter: ~50 frames give its std within ~20 %
    assert residual.std() == pytest.approx(0.001, rel=0.35)
    assert abs(residual.mean()) < 0.0006
    assert td[:, 4].max() > 0.055 and td[:, 4].min() < 0.025    # the sinusoid is there


def test_ground_truth_files_agree(rolling_run):
    sim, info, out = rolling_run
    tum = np.loadtxt(out / "groundtruth.tum")
    gt = np.loadtxt(out / "mav0" / "state_groundtruth_estimate0" / "data.csv", delimiter=",", skiprows=1)
    gt_ns = np.loadtxt(out / "mav0" / "state_groundtruth_estimate0" / "data.csv", delimiter=",",
                       skiprows=1, usecols=0, dtype=np.int64)
    imu_ns = np.loadtxt(out / "mav0" / "imu0" / "data.csv", delimiter=",", skiprows=1, usecols=0,
                        dtype=np.int64)
    np.testing.assert_array_equal(gt_ns, imu_ns)                  # 200 Hz at true IMU times
    np.testing.assert_allclose(tum[:, 0], gt_ns * 1e-9, atol=1e-6)
    np.testing.assert_allclose(tum[:, 1:4], gt[:, 1:4], atol=1e-8)
    q_tum, q_gt = tum[:, 4:8], gt[:, [5, 6, 7, 4]]                # xyzw vs wxyz
    np.testing.assert_allclose(np.abs(np.sum(q_tum * q_gt, axis=1)), 1.0, atol=1e-8)
    # poses are the ones the images were rendered from
    R_w_b, p_w_b = sim.traj.pose(sim.imu_t[::50])
    np.testing.assert_allclose(tum[::50, 1:4], p_w_b, atol=1e-8)
    assert so3.angle_between(so3.quat_to_matrix(tum[::50, 4:8]), R_w_b).max() < 1e-7
    # biases: the configured start, then a random walk
    np.testing.assert_allclose(gt[0, 11:14], sim.sc["imu"]["bias_gyro"], atol=1e-9)
    np.testing.assert_allclose(gt[0, 14:17], sim.sc["imu"]["bias_acc"], atol=1e-9)
    np.testing.assert_allclose(gt[:, 11:17], np.hstack([sim.bias_gyro, sim.bias_acc]), atol=1e-8)
    # velocity column is the derivative of the position column
    v_fd = np.gradient(gt[:, 1:4], 0.005, axis=0)
    np.testing.assert_allclose(gt[2:-2, 8:11], v_fd[2:-2], atol=2e-3)


def test_resolved_scenario_reloads(rolling_run):
    from td_vio_sim import scenario
    sim, info, out = rolling_run
    assert scenario.load(out / "scenario.yaml") == sim.sc
    assert yaml.safe_load((out / "info.yaml").read_text())["seed"] == 7


def test_vins_yaml_loads_with_opencv(rolling_run):
    sim, info, out = rolling_run
    path = out / "vins_config.yaml"
    assert path.read_text().startswith("%YAML:1.0")
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    assert fs.isOpened()
    assert fs.getNode("imu_topic").string() == "/imu0"
    assert fs.getNode("image_topic").string() == "/cam0/image_raw"
    assert fs.getNode("model_type").string() == "PINHOLE"
    assert int(fs.getNode("image_width").real()) == 752
    assert int(fs.getNode("image_height").real()) == 480
    assert fs.getNode("projection_parameters").getNode("fx").real() == pytest.approx(458.654)
    assert fs.getNode("distortion_parameters").getNode("k1").real() == pytest.approx(-0.28340811)
    T_b_c = sim.camera.T_b_c
    np.testing.assert_allclose(fs.getNode("extrinsicRotation").mat(), T_b_c[:3, :3], atol=1e-11)
    np.testing.assert_allclose(fs.getNode("extrinsicTranslation").mat().ravel(), T_b_c[:3, 3], atol=1e-11)
    assert int(fs.getNode("estimate_td").real()) == 1
    assert fs.getNode("td").real() == 0.0
    assert int(fs.getNode("rolling_shutter").real()) == 1
    assert fs.getNode("rolling_shutter_tr").real() == pytest.approx(TR)
    assert fs.getNode("g_norm").real() == pytest.approx(9.81)
    for key in ("acc_n", "gyr_n", "acc_w", "gyr_w", "max_cnt", "min_dist", "freq", "F_threshold",
                "max_solver_time", "max_num_iterations", "keyframe_parallax", "loop_closure",
                "visualize_camera_size", "equalize", "fisheye", "show_track"):
        assert not fs.getNode(key).empty(), key
    assert fs.getNode("pose_graph_save_path").string()
    fs.release()


def run_cli(*args):
    env = dict(os.environ, PATH="/usr/bin:/bin:" + os.environ.get("PATH", ""))
    return subprocess.run([sys.executable, str(CLI), *args], capture_output=True, text=True, env=env)


def test_cli_is_deterministic_for_a_seed(tmp_path):
    scen = str(REPO / "config" / "sim" / "ci_v1_01_gs_td0.yaml")
    outs = []
    for name, seed in (("a", "0"), ("b", "0"), ("c", "1")):
        res = run_cli("--scenario", scen, "--seed", seed, "--out", str(tmp_path / name),
                      "--duration", "1.5", "--no-asl")
        assert res.returncode == 0, res.stderr
        assert "frames per second" in res.stdout
        assert not (tmp_path / name / "mav0").exists()
        outs.append(read_bag(tmp_path / name / "sim.bag"))
    (img_a, imu_a), (img_b, imu_b), (img_c, imu_c) = outs
    assert len(img_a) == 30                    # 1.5 s of images at 20 Hz
    assert all(ta == tb and np.array_equal(a, b) for (ta, a), (tb, b) in zip(img_a, img_b))
    assert imu_a == imu_b
    # another seed: other noise, other scene
    assert any(not np.array_equal(a, c) for (_, a), (_, c) in zip(img_a, img_c))
    assert imu_a != imu_c


def test_cli_reports_bad_scenarios_by_file_and_key(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("trajectory:\n  type: euroc\n  sequence: V1_01_easy\ncamera:\n  shuter: rolling\n")
    res = run_cli("--scenario", str(bad), "--out", str(tmp_path / "o"))
    assert res.returncode == 2
    assert str(bad) in res.stderr and "camera" in res.stderr and "shuter" in res.stderr


def test_a_failed_image_write_stops_the_render(tmp_path):
    """An image that cannot be written (a full disk, say) is an error, not a
    finished folder with frames missing."""
    from td_vio_sim import camera, writers
    cam = camera.Camera(64, 48, (50.0, 50.0, 32.0, 24.0), (0.0, 0.0, 0.0, 0.0), np.eye(4))
    asl = writers.AslWriter(tmp_path, cam)
    image = np.zeros((48, 64), np.uint8)
    asl.write_image(1000, image)
    assert (Path(asl.cam_dir) / "data" / "1000.png").exists()
    # cam0/data replaced by a file: every further image write fails.
    data = Path(asl.cam_dir) / "data"
    for f in data.iterdir():
        f.unlink()
    data.rmdir()
    data.write_text("not a folder")
    with pytest.raises(OSError, match="2000.png"):
        asl.write_image(2000, image)
