"""Time-offset profiles, synthetic motion, sensor noise, exposure and motion blur."""
import numpy as np
import pytest

from td_vio_sim import scenario, so3, trajectory
from td_vio_sim.camera import load_euroc_cam0
from td_vio_sim.sensor import Sensor
from td_vio_sim.simulate import Simulation
from td_vio_sim.timeoffset import td_per_frame

T = np.arange(0, 60, 0.05)


def test_td_profiles():
    rng = np.random.default_rng(0)
    np.testing.assert_allclose(td_per_frame({"profile": "constant", "value": -0.06}, T, rng), -0.06)
    lin = td_per_frame({"profile": "linear", "value": 0.02, "rate": 0.001}, T, rng)
    np.testing.assert_allclose(lin, 0.02 + 0.001 * T, atol=1e-15)
    sin = td_per_frame({"profile": "sinusoid", "mean": 0.04, "amplitude": 0.025, "period": 12.0}, T, rng)
    np.testing.assert_allclose(sin, 0.04 + 0.025 * np.sin(2 * np.pi * T / 12.0), atol=1e-15)
    rw = td_per_frame({"profile": "random_walk", "value": 0.05, "sigma": 0.01}, T, rng)
    steps = np.diff(rw)
    # increments: sigma * sqrt(dt); 1200 samples give the std within ~4 %
    assert np.std(steps) == pytest.approx(0.01 * np.sqrt(0.05), rel=0.12)
    assert rw[0] == 0.05 and np.abs(rw).max() <= 0.2
    jit = td_per_frame({"profile": "constant", "value": 0.03, "jitter": 0.001}, T, rng)
    assert np.std(jit - 0.03) == pytest.approx(0.001, rel=0.12)
    with pytest.raises(ValueError, match="0.2"):
        td_per_frame({"profile": "linear", "value": 0.1, "rate": 0.01}, T, rng)


def test_synthetic_motion_has_requested_speed_and_rate():
    tr = trajectory.synthetic(seed=4, duration=30.0, speed=1.5, rotation_rate=2.0,
                              center=(0.0, 0.0, 1.4), extent=(2.0, 2.0, 0.5))
    k = tr.kinematics(np.arange(0.0, 30.0, 0.005))
    v = np.linalg.norm(k["v_w"], axis=1)
    w = np.linalg.norm(k["omega_b"], axis=1)
    # RMS over the sampled path is matched exactly before the spline fit,
    # which smooths it by well under 5 %
    assert np.sqrt(np.mean(v ** 2)) == pytest.approx(1.5, rel=0.05)
    assert np.sqrt(np.mean(w ** 2)) == pytest.approx(2.0, rel=0.05)
    p = k["p_w_b"]
    assert np.all(np.abs(p - [0.0, 0.0, 1.4]) <= np.array([2.0, 2.0, 0.5]) + 1e-6)
    # the camera (EuRoC cam0 mount) looks roughly horizontally: its optical
    # axis stays within 40 deg of the horizon
    R_w_c = k["R_w_b"] @ load_euroc_cam0().T_b_c[:3, :3]
    elevation = np.degrees(np.arcsin(R_w_c[:, 2, 2]))
    assert np.abs(elevation).max() < 40


def _sensor_cfg(**kw):
    cfg = scenario.validate({"trajectory": {"sequence": "V1_01_easy"}}, "<t>")["camera"]
    cfg.update(kw)
    return cfg


def test_sensor_noise_follows_shot_and_read_noise():
    cam = load_euroc_cam0()
    cfg = _sensor_cfg(read_noise=2.0, shot_noise=0.5, vignetting=0.0, blur_sigma=0.0, gain=1.0)
    sensor = Sensor(cam, cfg, np.random.default_rng(1))
    level = 100.0
    flat = np.full((cam.height, cam.width), level / 255.0, np.float32)
    clean = sensor.expose(flat, 0.0, noise=False).astype(float)
    noisy = sensor.expose(flat, 0.0).astype(float)
    assert np.all(clean == level)
    # var = read^2 + shot * level = 4 + 50; 8-bit rounding adds 1/12
    assert np.std(noisy - clean) == pytest.approx(np.sqrt(4 + 50 + 1 / 12), rel=0.03)
    assert abs(np.mean(noisy - clean)) < 0.05


def test_exposure_changes_scale_brightness():
    cam = load_euroc_cam0()
    cfg = _sensor_cfg(exposure_variation=0.2, exposure_period=8.0, vignetting=0.0, blur_sigma=0.0,
                      gain=1.0)
    sensor = Sensor(cam, cfg, np.random.default_rng(2))
    flat = np.full((cam.height, cam.width), 0.4, np.float32)
    t = np.linspace(0, 8, 17)
    means = np.array([sensor.expose(flat, ti, noise=False).mean() for ti in t])
    gains = np.array([sensor.exposure_gain(ti) for ti in t])
    np.testing.assert_allclose(means, np.round(0.4 * 255 * gains), atol=0.51)
    assert gains.max() - gains.min() > 0.35        # +-20 % really happens


def test_motion_blur_averages_the_exposure(short_scenario):
    base = short_scenario(trajectory={"type": "synthetic", "sequence": None, "duration": 3.0,
                                      "speed": 1.0, "rotation_rate": 2.5})
    blurred = scenario.validate(dict(base, camera=dict(base["camera"], motion_blur_time=0.02,
                                                       motion_blur_samples=4)), "<t>")
    sharp_sim, blur_sim = Simulation(base, seed=5), Simulation(blurred, seed=5)
    # the frame with the fastest rotation
    rate = np.linalg.norm(blur_sim.traj.kinematics(blur_sim.frame_t)["omega_b"], axis=1)
    i = int(np.argmax(rate[5:-5])) + 5
    assert rate[i] > 2.5
    sharp = sharp_sim.radiance(i)
    blur = blur_sim.radiance(i)
    # the blurred frame is the mean of renders across the 20 ms exposure
    # centred on the capture time
    t0 = blur_sim.frame_t[i]
    ref = np.mean([blur_sim.renderer.render(*blur_sim.camera_poses(np.array([t0 + s])))
                   for s in (-0.0075, -0.0025, 0.0025, 0.0075)], axis=0)
    np.testing.assert_allclose(blur, ref, atol=1e-5)

    def gradient_energy(img):
        return np.mean(np.abs(np.diff(img, axis=1))) + np.mean(np.abs(np.diff(img, axis=0)))
    # > 2.5 rad/s over 20 ms smears by > 20 px: clearly less image gradient
    assert gradient_energy(blur) < 0.8 * gradient_energy(sharp)
