"""Hand-held recording: walking-speed motion with pauses and pans from an exact
standstill, consumer sensors (pinhole camera, irregular frame intervals,
consumer IMU noise and biases), IMU driver faults in the bag, plain rooms."""
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from td_vio_sim import imu, scenario, simulate, trajectory
from td_vio_sim.scene import POSTER_DEPTH
from td_vio_sim.simulate import Simulation

REPO = Path(__file__).resolve().parents[2]
SIM_DIR = REPO / "config" / "sim"
CLI = REPO / "scripts" / "td_vio_simulate"


def handheld(duration=None, **sections):
    """handheld_room with changes: sections of {key: value}."""
    sc = scenario.load(SIM_DIR / "handheld_room.yaml")
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in sc.items()}
    if duration is not None:
        data["trajectory"]["duration"] = float(duration)
    for key, value in sections.items():
        data[key].update(value)
    return scenario.validate(data, "<test>")


def motion(traj, t0, t1, dt=0.005):
    t = np.arange(t0, t1, dt)
    k = traj.kinematics(t)
    return t, k, np.linalg.norm(k["v_w"], axis=1), np.linalg.norm(k["omega_b"], axis=1)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_handheld_motion_has_walking_speeds_pauses_and_slow_rotation(seed):
    sc = handheld()
    traj = simulate.make_trajectory(sc, seed)
    t_first = simulate.TD_MARGIN
    t, k, speed, rate = motion(traj, t_first, traj.t_end - simulate.TD_MARGIN)
    moving = speed > 0.05
    # walking: 0.2-0.8 m/s while moving (the rest is starting and stopping)
    assert speed.max() <= 0.8
    assert 0.2 <= np.median(speed[moving]) <= 0.8
    assert np.mean((speed[moving] >= 0.2) & (speed[moving] <= 0.8)) > 0.75
    assert 0.25 < moving.mean() < 0.9
    # rotation: at most 0.4 rad/s, 0.1-0.2 rad/s on average
    assert rate.max() <= 0.4
    assert 0.1 <= rate.mean() <= 0.2
    # body 1.2-1.6 m above the floor, inside the walking area (+ corner rounding)
    p = k["p_w_b"]
    assert p[:, 2].min() >= 1.2 and p[:, 2].max() <= 1.6
    half = np.array(sc["trajectory"]["walk_area"])
    assert np.all(np.abs(p[:, :2] - sc["trajectory"]["center"][:2]) <= half + 0.3)
    # pauses of 1-3 s standing still, and pans on the spot
    kinds = [a for a, _, _ in traj.script]
    assert "pause" in kinds and "pan" in kinds and "walk" in kinds
    for action, a, b in traj.script:
        if action == "pause" and b < traj.t_end:
            assert 1.0 <= b - a <= 3.0
            _, _, v, w = motion(traj, a + 0.3, b - 0.3)
            assert v.max() < 0.01 and w.max() < 0.01


@pytest.mark.parametrize("seed", [0, 5])
def test_handheld_starts_exactly_still_and_first_motion_is_reported(seed):
    sim = Simulation(handheld(duration=8.0), seed=seed)
    T = sim.traj
    fm = sim.first_motion_t
    first_motion_s = fm - sim.frame_t[0]
    assert 1.0 <= first_motion_s <= 2.5
    # exactly still from the first IMU reading until shortly before first motion
    _, _, speed, rate = motion(T, T.t_begin, fm - 0.5, 0.001)
    assert speed.max() < 1e-4 and rate.max() < 1e-4
    # first motion: the first time speed > 0.05 m/s or rate > 0.05 rad/s (0.1 ms)
    k = T.kinematics(np.array([fm - 2e-4, fm]))
    v = np.linalg.norm(k["v_w"], axis=1)
    w = np.linalg.norm(k["omega_b"], axis=1)
    assert v[0] <= 0.05 and w[0] <= 0.05
    assert v[1] > 0.05 or w[1] > 0.05
    assert trajectory.first_motion(T) == fm


def test_first_motion_of_a_euroc_take_off(short_scenario):
    """V1_01 takes off about 5.3 s after its first ground-truth sample."""
    sim = Simulation(short_scenario(trajectory={"sequence": "V1_01_easy", "start": 3.0,
                                                "duration": 4.0}), seed=0)
    assert 1.5 < sim.first_motion_t - sim.frame_t[0] < 2.6
    synth = Simulation(short_scenario(trajectory={"type": "synthetic", "sequence": None,
                                                  "duration": 2.0}), seed=0)
    # synthetic motion never rests: it moves from the first IMU reading on
    assert synth.first_motion_t == synth.traj.t_begin


def test_seeds_give_independent_cases():
    a, b, a2 = (Simulation(handheld(duration=6.0), seed=s) for s in (0, 1, 0))
    R_a, p_a = a.traj.pose(a.frame_t)
    _, p_b = b.traj.pose(a.frame_t)
    _, p_a2 = a2.traj.pose(a.frame_t)
    np.testing.assert_array_equal(p_a, p_a2)                 # deterministic for a seed
    assert np.linalg.norm(p_a[0] - p_b[0]) > 0.1             # another start
    assert not np.allclose(a.scene.room_lo, b.scene.room_lo)          # another room
    assert not np.allclose(a.scene.boxes[0][0], b.scene.boxes[0][0])
    assert a.bias_gyro0 != b.bias_gyro0 and a.bias_gyro0 == a2.bias_gyro0


def test_frame_intervals_are_irregular_and_stamps_increase():
    sim = Simulation(handheld(duration=20.0), seed=3)
    intervals = np.diff(sim.frame_ns) * 1e-9
    assert intervals.min() >= 0.040 - 1e-9 and intervals.max() <= 0.060 + 1e-9
    # uniform in 40-60 ms: std 20 ms / sqrt(12) = 5.8 ms, both ends reached
    assert np.std(intervals) == pytest.approx(0.02 / np.sqrt(12), rel=0.1)
    assert intervals.min() < 0.041 and intervals.max() > 0.059
    assert np.mean(intervals) == pytest.approx(0.05, abs=0.001)
    assert len(sim.frame_ns) == pytest.approx(400, abs=12)
    assert np.all(np.diff(sim.stamp_ns) > 0)
    np.testing.assert_array_equal(sim.frame_ns - sim.stamp_ns, 35_000_000)   # td +35 ms
    other = Simulation(handheld(duration=20.0), seed=4)
    assert not np.array_equal(np.diff(other.frame_ns)[:50], np.diff(sim.frame_ns)[:50])


def test_consumer_imu_noise_has_vins_meaning():
    """acc_n / gyr_n: std of one reading's noise; acc_w / gyr_w: std of the bias
    derivative, so a step of dt moves a bias by N(0, (w dt)^2)."""
    sim = Simulation(handheld(duration=30.0), seed=2)
    dt = 1.0 / 200.0
    white_g = sim.gyro - sim.gyro_true - sim.bias_gyro
    white_a = sim.acc - sim.acc_true - sim.bias_acc
    # 6100 x 3 samples: ~0.5 % spread of a std estimate; 3 % is > 5 sigma
    assert np.std(white_g) == pytest.approx(0.01, rel=0.03)
    assert np.std(white_a) == pytest.approx(0.1, rel=0.03)
    assert np.std(np.diff(sim.bias_gyro, axis=0)) == pytest.approx(1e-4 * dt, rel=0.03)
    assert np.std(np.diff(sim.bias_acc, axis=0)) == pytest.approx(1e-3 * dt, rel=0.03)
    # consumer turn-on biases, drawn from the seed
    assert np.all((np.abs(sim.bias_gyro[0]) >= 0.01) & (np.abs(sim.bias_gyro[0]) <= 0.03))
    assert np.all((np.abs(sim.bias_acc[0]) >= 0.05) & (np.abs(sim.bias_acc[0]) <= 0.15))
    np.testing.assert_allclose(sim.bias_gyro[0], sim.bias_gyro0)
    given = Simulation(handheld(duration=3.0, imu={"bias_gyro": [0.02, -0.01, 0.015]}), seed=2)
    np.testing.assert_allclose(given.bias_gyro[0], [0.02, -0.01, 0.015])


def test_bag_order_duplicates_and_swaps_at_the_asked_fractions():
    ns = 1_000_000_000 + 5_000_000 * np.arange(20000, dtype=np.int64)
    receive, index = imu.bag_order(ns, 0.01, 0.001, np.random.default_rng(0))
    stamps = ns[index]
    assert np.all(np.diff(receive) > 0)                       # bag time never goes back
    assert sorted(set(index.tolist())) == list(range(len(ns)))  # every reading is there
    assert len(index) - len(ns) == 200                        # 1 % written twice
    assert np.sum(np.diff(stamps) == 0) == 200                # ... with the same stamp
    assert np.sum(np.diff(stamps) < 0) == 20                  # 20 swapped neighbours
    receive0, index0 = imu.bag_order(ns, 0.0, 0.0, np.random.default_rng(0))
    np.testing.assert_array_equal(receive0, ns)               # no faults: clean order
    np.testing.assert_array_equal(index0, np.arange(len(ns)))


def read_bag_imu(path):
    import rosbag
    out = []
    with rosbag.Bag(str(path)) as bag:
        for topic, msg, t in bag.read_messages(topics=["/imu0"]):
            out.append((t.to_nsec(), msg.header.stamp.to_nsec(), msg.header.seq,
                        (msg.angular_velocity.x, msg.linear_acceleration.z)))
    return out


def test_bag_carries_the_driver_faults_and_the_asl_folder_stays_clean(tmp_path):
    sc = handheld(duration=3.0, camera={"scale": 0.1},
                  imu={"duplicate_fraction": 0.02, "reorder_fraction": 0.01})
    sim, info = simulate.run(sc, 1, str(tmp_path), progress=False)
    msgs = read_bag_imu(tmp_path / "sim.bag")
    bag_time = np.array([m[0] for m in msgs])
    stamps = np.array([m[1] for m in msgs])
    n = len(sim.imu_ns)
    assert len(msgs) == info["bag_imu_messages"] == n + round(0.02 * n)
    assert np.all(np.diff(bag_time) >= 0)
    dup = np.nonzero(np.diff(stamps) == 0)[0]
    assert len(dup) == info["imu_duplicates"] == round(0.02 * n)
    assert all(msgs[i][3] == msgs[i + 1][3] and msgs[i][2] == msgs[i + 1][2] for i in dup)
    assert np.sum(np.diff(stamps) < 0) == info["imu_reordered_pairs"] == round(0.01 * n)
    np.testing.assert_array_equal(np.unique(stamps), sim.imu_ns)
    # ASL: every reading once, in time order
    asl_ns = np.loadtxt(tmp_path / "mav0" / "imu0" / "data.csv", delimiter=",", comments="#",
                        usecols=0, dtype=np.int64)
    np.testing.assert_array_equal(asl_ns, sim.imu_ns)


def test_pinhole_vins_yaml_describes_the_camera_and_the_overrides(tmp_path):
    sc = handheld(duration=2.0, vins={"max_cnt": 40, "td": 0.02, "estimate_td": 0})
    sim, info = simulate.run(sc, 0, str(tmp_path), write_bag=False, write_asl=False,
                             progress=False)
    path = tmp_path / "vins_config.yaml"
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    assert fs.getNode("model_type").string() == "PINHOLE"
    assert int(fs.getNode("image_width").real()) == 640
    assert int(fs.getNode("image_height").real()) == 360
    proj = fs.getNode("projection_parameters")
    assert [proj.getNode(k).real() for k in ("fx", "fy", "cx", "cy")] == [460.0, 460.0, 320.0, 180.0]
    dist = fs.getNode("distortion_parameters")
    assert [dist.getNode(k).real() for k in ("k1", "k2", "p1", "p2")] == [0.0] * 4
    T_b_c = np.array(sc["camera"]["T_b_c"]).reshape(4, 4)
    np.testing.assert_allclose(fs.getNode("extrinsicRotation").mat(), T_b_c[:3, :3], atol=1e-11)
    np.testing.assert_allclose(fs.getNode("extrinsicTranslation").mat().ravel(), T_b_c[:3, 3], atol=1e-11)
    # the consumer IMU as simulated, and the vins section
    assert [fs.getNode(k).real() for k in ("acc_n", "gyr_n", "acc_w", "gyr_w")] == [0.1, 0.01, 0.001, 1e-4]
    assert int(fs.getNode("max_cnt").real()) == 40
    assert fs.getNode("td").real() == 0.02
    assert int(fs.getNode("estimate_td").real()) == 0
    # every key of td_vio's VINS-Mono EuRoC configuration is there
    euroc = cv2.FileStorage(str(REPO / "config" / "euroc" / "euroc_config.yaml"), cv2.FILE_STORAGE_READ)
    missing = [k for k in euroc.root().keys() if fs.getNode(k).empty()]
    assert missing == []
    # ... with the same kind of value (td_vio's reader wants numbers as numbers)
    kinds = [(k, euroc.getNode(k).type(), fs.getNode(k).type()) for k in euroc.root().keys()]
    number = (cv2.FileNode_INT, cv2.FileNode_REAL)
    assert [k for k, a, b in kinds if (a in number) != (b in number) or
            (a not in number and a != b)] == []
    fs.release()
    euroc.release()
    # images have the pinhole's size
    assert sim.image(0).shape == (360, 640)
    assert info["camera_model"] == "pinhole" and info["vins_max_cnt"] == 40


def test_plain_room_has_painted_walls_and_posters():
    sim = Simulation(handheld(duration=4.0), seed=0)
    scene, n_photo = sim.scene, 10
    # walls and ceiling: the two painted tiles after the photos and weak tiles
    assert all(scene.tile[f] >= n_photo + 2 for f in (0, 1, 2, 3, 5))
    posters = [(lo, hi) for lo, hi in scene.boxes if np.min(hi - lo) == pytest.approx(POSTER_DEPTH)]
    assert len(posters) == sim.sc["scene"]["posters"] == 30
    for lo, hi in posters:
        on_wall = (np.isclose(lo[:2], scene.room_lo[:2]) | np.isclose(hi[:2], scene.room_hi[:2]))
        assert on_wall.any() and 0.8 < 0.5 * (lo[2] + hi[2]) < 2.3
    # paint is nearly flat, far flatter than a photograph on a poster
    atlas = scene.atlas

    def tile_texels(k):
        x, y = int(atlas.ox[0, k]), int(atlas.oy[0, k])
        return atlas.image[y:y + 512, x:x + 512]
    for k in {int(scene.tile[f]) for f in (0, 1, 2, 3, 5)}:
        assert tile_texels(k).std() < 0.02
    assert tile_texels(int(scene.tile[6 + 6 * (len(scene.boxes) - 1)])).std() > 0.1
    # painted walls fill much of the view, but not all of it: sparse texture
    from td_vio_sim.render import Renderer
    renderer = Renderer(sim.camera, scene)
    painted_share = []
    for i in np.linspace(0, len(sim.frame_t) - 1, 8).astype(int):
        _, face, _, _ = renderer.cast(*sim.camera_poses(sim.frame_row_times(i)))
        painted_share.append(np.isin(face, [0, 1, 2, 3, 5]).mean())
    assert 0.3 < np.mean(painted_share) < 0.9


def run_cli(*args):
    env = dict(os.environ, PATH="/usr/bin:/bin:" + os.environ.get("PATH", ""))
    return subprocess.run([sys.executable, str(CLI), *args], capture_output=True, text=True, env=env)


def test_cli_td_and_max_cnt_overrides(tmp_path):
    out = tmp_path / "o"
    res = run_cli("--scenario", str(SIM_DIR / "ci_handheld.yaml"), "--seed", "4", "--out", str(out),
                  "--duration", "1.5", "--no-bag", "--no-asl", "--td", "0.07", "--max-cnt", "20")
    assert res.returncode == 0, res.stderr
    td = np.loadtxt(out / "td.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(td[:, 4], 0.07)
    resolved = scenario.load(out / "scenario.yaml")
    assert resolved["td"]["profile"] == "constant" and resolved["td"]["value"] == 0.07
    assert resolved["vins"]["max_cnt"] == 20
    assert "--td 0.07 --max-cnt 20" in (out / "scenario.yaml").read_text()
    info = yaml.safe_load((out / "info.yaml").read_text())
    assert info["overrides"] == {"td": 0.07, "max_cnt": 20}
    assert info["td_min"] == info["td_max"] == 0.07 and info["vins_max_cnt"] == 20
    fs = cv2.FileStorage(str(out / "vins_config.yaml"), cv2.FILE_STORAGE_READ)
    assert int(fs.getNode("max_cnt").real()) == 20
    fs.release()
    res = run_cli("--scenario", str(SIM_DIR / "ci_handheld.yaml"), "--out", str(tmp_path / "bad"),
                  "--td", "0.3")
    assert res.returncode == 2 and "td.value" in res.stderr and "command line" in res.stderr
