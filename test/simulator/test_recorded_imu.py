"""Recorded-IMU mode: the bag and ASL IMU are the real EuRoC readings of the
flight inside the window, frames come at the flight's real cam0 stamps, and
the recorded gyro is checked against the trajectory before it is used."""
import numpy as np
import pytest
import yaml

from td_vio_sim import recorded, scenario, simulate
from td_vio_sim.paths import shared_data_dir
from td_vio_sim.simulate import Simulation


def recorded_scenario(sequence="V1_02_medium", start=12.0, duration=3.0, **sections):
    data = {"name": "recorded_test",
            "trajectory": {"type": "euroc", "sequence": sequence, "start": start,
                           "duration": duration},
            "imu": {"source": "recorded"}}
    for key, value in sections.items():
        data.setdefault(key, {}).update(value)
    return scenario.validate(data, "<test>")


def read_csv_rows(path):
    ns = np.loadtxt(path, delimiter=",", comments="#", usecols=0, dtype=np.int64)
    values = np.loadtxt(path, delimiter=",", comments="#", usecols=range(1, 7))
    return ns, values


@pytest.fixture(scope="module")
def v1_02():
    return Simulation(recorded_scenario(), seed=0)


def test_recorded_imu_is_the_csv_inside_the_window(v1_02):
    sim = v1_02
    csv = shared_data_dir() / "euroc_imu" / "V1_02_medium" / "imu0.csv"
    ns, values = read_csv_rows(csv)
    t_end_ns = sim.traj.t_ref_ns + int(round(sim.traj.t_end * 1e9))
    inside = (ns >= sim.t0_ns) & (ns <= t_end_ns)
    # every recorded reading of the window, unchanged, and nothing else
    np.testing.assert_array_equal(sim.imu_ns, ns[inside])
    np.testing.assert_array_equal(np.hstack([sim.gyro, sim.acc]), values[inside])
    assert len(sim.imu_ns) == pytest.approx(sim.traj.duration * 200, abs=2)
    # real sensor: it differs from the ideal spline IMU by vibration, noise and bias
    assert np.sqrt(np.mean((sim.gyro - sim.gyro_true) ** 2)) > 0.01
    # the ideal IMU still agrees with it to the real sensor's level
    assert np.abs(np.mean(sim.acc - sim.acc_true, axis=0)).max() < 0.3


def test_frames_are_the_flights_cam0_stamps(v1_02):
    sim = v1_02
    cam0 = np.loadtxt(shared_data_dir() / "euroc_imu" / "V1_02_medium" / "cam0_timestamps.txt",
                      dtype=np.int64)
    first = np.searchsorted(cam0, sim.frame_ns[0])
    np.testing.assert_array_equal(sim.frame_ns, cam0[first:first + len(sim.frame_ns)])
    assert len(sim.frame_ns) == 60                         # 3 s of 20 Hz images
    assert sim.frame_ns[0] - sim.imu_ns[0] >= simulate.TD_MARGIN * 1e9 - 5e6


def test_gyro_check_passes_for_the_real_flight(v1_02):
    check = v1_02.gyro_check
    assert abs(check["shift_ms"]) < 5.0
    # the data README: about 0.08 rad/s RMS including vibration; 0.2 is the limit
    assert 0.03 < check["rms"] < 0.2
    assert check["correlation"] > 0.95


def test_gyro_check_rejects_a_shifted_clock(v1_02):
    sim = v1_02
    with pytest.raises(ValueError, match=r"V1_02_medium.*shift -2[0-9]\.\d ms"):
        recorded.check_gyro(sim.traj, sim.imu_ns + 25_000_000, sim.gyro, "V1_02_medium")


def test_gyro_check_rejects_the_imu_of_another_flight(v1_02):
    sim = v1_02
    _, gyro_other, _ = recorded.load_imu("V1_03_difficult")
    other = gyro_other[4000:4000 + len(sim.imu_ns)]
    with pytest.raises(ValueError, match="recorded IMU of V1_02_medium does not match"):
        recorded.check_gyro(sim.traj, sim.imu_ns, other, "V1_02_medium")
    # a wrong frame (x and y exchanged) fails too
    with pytest.raises(ValueError, match="V1_02_medium"):
        recorded.check_gyro(sim.traj, sim.imu_ns, sim.gyro[:, [1, 0, 2]], "V1_02_medium")


def test_true_biases_come_from_the_ground_truth_csv(v1_02):
    sim = v1_02
    gt = shared_data_dir() / "euroc_gt" / "V1_02_medium.csv"
    gt_ns = np.loadtxt(gt, delimiter=",", comments="#", usecols=0, dtype=np.int64)
    gt_b = np.loadtxt(gt, delimiter=",", comments="#", usecols=range(11, 17))
    # the IMU and the ground truth share their stamps in V1_02 (both 200 Hz)
    common, i_sim, i_gt = np.intersect1d(sim.imu_ns, gt_ns, return_indices=True)
    assert len(common) > 100
    np.testing.assert_allclose(np.hstack([sim.bias_gyro, sim.bias_acc])[i_sim], gt_b[i_gt], atol=1e-12)
    # MH_03 has no csv ground truth: zeros
    mh = Simulation(recorded_scenario("MH_03_medium", start=15.1, duration=2.0), seed=0)
    assert not mh.bias_gyro.any() and not mh.bias_acc.any()


def test_standstill_inside_a_flight_is_held(v1_02):
    """MH_03 stands on the ground from 7.5 s to take-off at 16.6 s: the window
    from 15.1 s holds it exactly still, while the recorded gyro shows only the
    real sensor (bias and noise)."""
    sim = Simulation(recorded_scenario("MH_03_medium", start=15.1, duration=3.0), seed=0)
    # held until the blend into the take-off (0.5 s, ending 0.2 s before the
    # first 2 cm / 1 deg of motion)
    still = sim.imu_t < sim.first_motion_t - 0.8
    assert still.sum() > 100
    assert np.abs(sim.gyro_true[still]).max() < 1e-3
    assert np.linalg.norm(sim.kin["v_w"][still], axis=1).max() < 1e-3
    # the real gyro at rest: its bias, about 0.08 rad/s in z for the ADIS16448
    assert np.abs(sim.gyro[still].mean(axis=0)[2] - 0.077) < 0.01
    assert 1.0 < sim.first_motion_t - sim.frame_t[0] < 2.0


def test_run_writes_the_real_imu_and_the_check(tmp_path):
    sc = recorded_scenario(start=2.0, duration=2.0, camera={"scale": 0.1})
    sim, info = simulate.run(sc, 0, str(tmp_path), write_bag=False, progress=False)
    written = yaml.safe_load((tmp_path / "info.yaml").read_text())
    assert written["imu_source"] == "recorded"
    assert abs(written["gyro_check_shift_ms"]) < 5.0 and written["gyro_check_rms"] < 0.2
    assert written["gyro_check_rms"] == pytest.approx(sim.gyro_check["rms"])
    ns, values = read_csv_rows(tmp_path / "mav0" / "imu0" / "data.csv")
    np.testing.assert_array_equal(ns, sim.imu_ns)
    np.testing.assert_array_equal(values, np.hstack([sim.gyro, sim.acc]))
    # V1_02 takes off 3.6 s after its first ground-truth sample
    assert 1.2 < written["first_motion_s"] < 1.8
    assert written["first_motion_ns"] == pytest.approx(
        written["first_frame_ns"] + written["first_motion_s"] * 1e9, abs=2)


def test_recorded_imu_needs_a_euroc_flight_with_data():
    with pytest.raises(scenario.ScenarioError, match="imu.source"):
        scenario.validate({"trajectory": {"type": "synthetic", "duration": 5.0},
                           "imu": {"source": "recorded"}}, "<t>")
    with pytest.raises(scenario.ScenarioError, match="camera.interval_jitter"):
        recorded_scenario(camera={"interval_jitter": 0.01})
    with pytest.raises(FileNotFoundError, match="no recorded IMU for EuRoC sequence 'MH_01_easy'"):
        Simulation(recorded_scenario("MH_01_easy", start=5.0, duration=2.0), seed=0)
