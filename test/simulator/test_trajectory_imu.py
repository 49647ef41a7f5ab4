"""Trajectory spline and IMU: fidelity to EuRoC ground truth, consistency of the
IMU with the poses, noise statistics, gravity convention against real data."""
import numpy as np
import pytest

from td_vio_sim import imu, so3, trajectory
from td_vio_sim.paths import euroc_gt_file, shared_data_dir
from td_vio_sim.simulate import Simulation


def test_spline_follows_euroc_ground_truth():
    tr = trajectory.from_euroc("V1_03_difficult", start=10.0, duration=20.0, knot_dt=0.05)
    t_abs, p, q = trajectory.load_tum(euroc_gt_file("V1_03_difficult"))
    t = t_abs - t_abs[0]
    sel = (t >= tr.t_begin) & (t <= tr.t_end)
    R_w_b, p_w_b = tr.pose(t[sel])
    e_p = np.linalg.norm(p_w_b - p[sel], axis=1)
    e_R = np.degrees(so3.angle_between(R_w_b, so3.quat_to_matrix(q[sel])))
    # The ground truth itself carries ~0.05 deg of Vicon/vibration noise that a
    # smooth C4 spline must not follow; millimetre and 0.15 deg RMS are well below
    # what a VIO estimator can resolve, yet catch any frame or timing mistake.
    assert np.sqrt(np.mean(e_p ** 2)) < 0.002
    assert np.sqrt(np.mean(e_R ** 2)) < 0.15
    assert e_R.max() < 0.6
    # real flight dynamics are kept: V1_03 reaches > 1.5 m/s and > 1.5 rad/s
    k = tr.kinematics(np.arange(tr.t_begin, tr.t_end, 0.005))
    assert np.linalg.norm(k["v_w"], axis=1).max() > 1.0
    assert np.linalg.norm(k["omega_b"], axis=1).max() > 1.0


def _cubic(samples, k, s):
    """Lagrange cubic through samples k-1..k+2 at fractional position k+s."""
    y0, y1, y2, y3 = samples[k - 1], samples[k], samples[k + 1], samples[k + 2]
    return (y0 * (-s * (s - 1) * (s - 2) / 6) + y1 * ((s + 1) * (s - 1) * (s - 2) / 2)
            + y2 * (-(s + 1) * s * (s - 2) / 2) + y3 * ((s + 1) * s * (s - 1) / 6))


def _integrate(gyro, acc, dt, R0, v0, p0, g, k_begin, k_end):
    """RK4 strapdown integration of IMU samples, inputs interpolated between
    samples by cubics (a standard high-order scheme on the sample stream only)."""
    gw = np.array([0.0, 0.0, -g])

    def f(R, v, w, a):
        return R @ so3.hat(w), R @ a + gw, v

    R, v, p = R0.copy(), v0.copy(), p0.copy()
    for k in range(k_begin, k_end):
        w0, a0 = gyro[k], acc[k]
        wm, am = _cubic(gyro, k, 0.5), _cubic(acc, k, 0.5)
        w1, a1 = gyro[k + 1], acc[k + 1]
        dR1, dv1, dp1 = f(R, v, w0, a0)
        dR2, dv2, dp2 = f(R + 0.5 * dt * dR1, v + 0.5 * dt * dv1, wm, am)
        dR3, dv3, dp3 = f(R + 0.5 * dt * dR2, v + 0.5 * dt * dv2, wm, am)
        dR4, dv4, dp4 = f(R + dt * dR3, v + dt * dv3, w1, a1)
        R = R + dt / 6 * (dR1 + 2 * dR2 + 2 * dR3 + dR4)
        v = v + dt / 6 * (dv1 + 2 * dv2 + 2 * dv3 + dv4)
        p = p + dt / 6 * (dp1 + 2 * dp2 + 2 * dp3 + dp4)
        u, _, vt = np.linalg.svd(R)
        R = u @ vt
    return R, v, p


@pytest.mark.parametrize("sequence", ["V1_03_difficult", "MH_04_difficult"])
def test_noise_free_imu_integrates_to_ground_truth(short_scenario, sequence):
    sc = short_scenario(trajectory={"sequence": sequence, "start": 20.0, "duration": 10.6},
                        imu={"noise": False, "bias_gyro": [0, 0, 0], "bias_acc": [0, 0, 0]})
    sim = Simulation(sc, seed=0)
    k = sim.kin
    dt = 1.0 / sc["imu"]["rate_hz"]
    k0, k1 = 1, 1 + 2000                       # 10 s of samples
    R, v, p = _integrate(sim.gyro, sim.acc, dt, k["R_w_b"][k0], k["v_w"][k0], k["p_w_b"][k0],
                         sc["imu"]["gravity"], k0, k1)
    # ground truth = body pose at the true IMU time (the TUM output)
    assert np.linalg.norm(p - k["p_w_b"][k1]) < 1e-3        # 1 mm (measured ~25 um)
    assert np.linalg.norm(v - k["v_w"][k1]) < 1e-4          # measured ~5e-6 m/s
    assert so3.angle_between(R, k["R_w_b"][k1]) < 1e-6       # rad (measured ~1e-7)
    # and the dead-reckoned path really moved (not a trivial pass)
    assert np.linalg.norm(k["p_w_b"][k1] - k["p_w_b"][k0]) > 0.5


def test_imu_noise_matches_adis16448(short_scenario):
    sc = short_scenario(trajectory={"duration": 30.0})
    sim = Simulation(sc, seed=3)
    noise = imu.euroc_imu_noise()
    dt = 1.0 / sc["imu"]["rate_hz"]
    white_g = sim.gyro - sim.gyro_true - sim.bias_gyro
    white_a = sim.acc - sim.acc_true - sim.bias_acc
    # 6000 x 3 samples: the std estimate has ~0.5 % spread; 3 % is > 5 sigma
    assert np.std(white_g) == pytest.approx(noise["gyroscope_noise_density"] / np.sqrt(dt), rel=0.03)
    assert np.std(white_a) == pytest.approx(noise["accelerometer_noise_density"] / np.sqrt(dt), rel=0.03)
    assert np.std(np.diff(sim.bias_gyro, axis=0)) == pytest.approx(
        noise["gyroscope_random_walk"] * np.sqrt(dt), rel=0.03)
    assert np.std(np.diff(sim.bias_acc, axis=0)) == pytest.approx(
        noise["accelerometer_random_walk"] * np.sqrt(dt), rel=0.03)
    np.testing.assert_allclose(sim.bias_gyro[0], sc["imu"]["bias_gyro"])
    np.testing.assert_allclose(sim.bias_acc[0], sc["imu"]["bias_acc"])


def test_gravity_convention_matches_real_euroc_imu(short_scenario):
    """V1_01 starts standing still: the simulated accelerometer must point where
    the real ADIS16448 pointed (specific force, body frame)."""
    real = np.loadtxt(shared_data_dir() / "euroc_v101_micro" / "mav0" / "imu0" / "data.csv",
                      delimiter=",", comments="#", skiprows=1, max_rows=600)
    sc = short_scenario(trajectory={"sequence": "V1_01_easy", "start": 1.0, "duration": 2.0},
                        imu={"noise": False, "bias_gyro": [0, 0, 0], "bias_acc": [0, 0, 0]})
    sim = Simulation(sc, seed=0)
    t_real = (real[:, 0].astype(np.int64) - sim.imu_ns[0]) * 1e-9
    sel = (t_real >= 0) & (t_real <= 2.0)
    a_real = real[sel, 4:7].mean(axis=0)
    a_sim = sim.acc.mean(axis=0)
    assert np.linalg.norm(a_sim) == pytest.approx(9.81, abs=0.02)
    cosang = a_real @ a_sim / np.linalg.norm(a_real) / np.linalg.norm(a_sim)
    # real biases (~0.1 m/s^2) and ground-truth attitude error allow ~1 deg
    assert np.degrees(np.arccos(min(cosang, 1.0))) < 2.0
    # the standstill is held exactly (the ground truth's ~0.03 rad/s wobble is
    # not real motion): noise-free gyro and acceleration vanish
    assert np.abs(sim.gyro).max() < 1e-3
    assert np.linalg.norm(sim.kin["a_w"], axis=1).max() < 0.01
