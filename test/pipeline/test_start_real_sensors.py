"""td_vio_run from the initialiser on the unkind benches, as a user runs it: a
handheld recording (consumer IMU with duplicate and reordered stamps, 640x360
pinhole, irregular 20 Hz frames, plain room, -45 ms) and a flight with the
RECORDED EuRoC IMU (V1_02, +60 ms). Each run must start from rest before the
first motion, cover the rest without a reset, and keep ATE and td near their
measured values. A start in motion that is off (5 % scale, 1 deg tilt, td
40 ms) must be forgotten within 10 s.

The bounds are the measured values (deterministic runs) with the margin given
by each constant's comment."""
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from td_vio_eval import trajectory_io as tio
from runner_helpers import run_td_vio

REPO = Path(__file__).resolve().parents[2]
SIMULATE = REPO / "scripts" / "td_vio_simulate"


def render(root, scenario, seed=0, td=None):
    out = root / ("%s_s%d" % (scenario, seed))
    env = dict(os.environ, PATH="/usr/bin:/bin:" + os.environ.get("PATH", ""))
    extra = [] if td is None else ["--td", str(td)]
    subprocess.run(["/usr/bin/python3", str(SIMULATE), "--scenario", str(REPO / "config" / "sim" / (scenario + ".yaml")),
                    "--seed", str(seed), "--out", str(out), "--no-asl", "--quiet"] + extra, check=True, env=env)
    return out


def run(data, out, *extra):
    summary, p = run_td_vio(data / "vins_config.yaml", data / "sim.bag", out, data / "groundtruth.tum", *extra)
    with open(data / "info.yaml") as f:
        info = yaml.safe_load(f)
    print(p.stdout)
    return summary, info, p


def load_tum(path):
    d = np.loadtxt(path, comments="#", ndmin=2)
    return d[:, 0], d[:, 1:4]


def sim3_scale_after(out, data, start_s):
    """Scale of the Sim(3) alignment (Umeyama) of the positions estimated after
    start_s (from the first estimate) to ground truth."""
    t, p = load_tum(out / "trajectory.tum")
    tg, pg = load_tum(data / "groundtruth.tum")
    sel = t >= t[0] + start_s
    est = p[sel]
    ref = np.stack([np.interp(t[sel], tg, pg[:, i]) for i in range(3)], axis=1)
    me, mr = est.mean(0), ref.mean(0)
    E, R = est - me, ref - mr
    U, S, Vt = np.linalg.svd(R.T @ E / len(E))
    D = np.eye(3)
    if np.linalg.det(U @ Vt) < 0:
        D[2, 2] = -1
    var_e = (E ** 2).sum() / len(E)
    return float(np.trace(np.diag(S) @ D) / var_e)


def td_errors_after(out, data, start_s):
    """|td_k - true td| [s] of the frames estimated after start_s."""
    est = np.loadtxt(out / "td_bias.csv", delimiter=",", comments="#", ndmin=2)
    truth = tio.read_sim_td(str(data / "td.csv"))
    sel = est[:, 0] >= est[0, 0] + start_s
    idx = np.clip(np.searchsorted(truth["stamp_s"], est[sel, 0] - 1e-4), 0, len(truth["stamp_s"]) - 1)
    return np.abs(est[sel, 2] - truth["td_s"][idx])


@pytest.fixture(scope="module")
def benches(tmp_path_factory):
    root = tmp_path_factory.mktemp("start_benches")
    return {name: render(root, name) for name in ("ci_handheld", "ci_real_imu_v1_02_tdp060")}


def assert_start(summary, info, bounds):
    delay = summary["time_to_first_estimate_s"] - info["first_motion_s"]
    print("first estimate %.2f s after the first motion, coverage %.3f, resets %d, ATE %.4f m" % (
        delay, summary["coverage"], summary["resets"], summary["ate_m"]))
    assert summary["resets"] == 0, summary["reset_reasons"]
    assert delay < bounds["delay_s"], delay
    assert summary["coverage"] > bounds["coverage"], summary["coverage"]
    assert summary["ate_m"] < bounds["ate_m"], summary["ate_m"]


# Measured (deterministic runs, seed 0 of each bench): both benches stand
# still at first and start from rest, the handheld first estimate 1.10 s
# before the first motion, coverage 0.975, ATE 0.0199 m, td RMS after 5 s
# 2.23 ms; recorded-IMU flight 1.03 s before take-off, 0.975, 0.0295 m,
# 2.87 ms. (Without landmark copies, the default before: handheld 0.0205 m
# and 1.79 ms, recorded IMU 0.0402 m and 2.83 ms.) Bounds: the delay plus
# 0.25 s (one initialiser attempt interval and a frame: a start that waits for
# the first motion fails), coverage 0.015 below (0.3 s of the 20 s clip), ATE
# and td RMS 25 % above (a deterministic run; 25 % leaves room for compiler
# and platform differences, and an estimator that is 1.5x worse fails).
HANDHELD = dict(delay_s=-0.85, coverage=0.960, ate_m=0.025, td_ms=2.8)
REAL_IMU = dict(delay_s=-0.78, coverage=0.960, ate_m=0.037, td_ms=3.6)
# From starts that are off by 5 % scale, 1 deg tilt and 40 ms of td (each
# sign pair; the start is in motion, where a scale error means something):
# the estimate after 10 s must be as good as from the exact state, i.e. the
# error of the start is forgotten. On the handheld clip that path is chaotic:
# each start's td moved by -0.4..+0.3 us in 0.1 us steps (44 runs, seed 0)
# moved the Sim(3) scale after 10 s over 0.9475-0.9634 against 0.9525 from
# the exact start (-0.50 to +1.09 %) and td RMS over 0.98-2.52 ms, mostly from
# the (+5 %, +1 deg, +40 ms) start; the exact one stayed within 1.29-1.33 ms
# (measured without landmark copies). Another platform's floating-point
# rounding can land anywhere in that spread. With the copies (the default):
# 0.9507-0.9573 against 0.9564 (0.57 %), td RMS 1.25-1.87 ms, mean 1.41 ms.
# Bounds: scale within 2 % of the exact start's (a start that kept half its
# 5 % error fails), td RMS of every start under 3.5 ms and of the five
# starts' mean under 2.0 ms (about 40 % above the largest). The recorded-IMU
# flight shows no such spread (scale difference 0.00 %, td RMS 2.74-2.75 ms
# from every start): the goal's 1 % and 25 % above. The scale error of the
# exact start itself (4.36 % handheld, 0.05 % recorded IMU; without copies
# 4.75 % and 0.59 %) is the estimator's accuracy on that motion: 25 % above
# on the handheld clip; on the flight 0.62 % as before, since its seeds 1
# and 2 end 0.73 and 0.87 % off, and seed 0's 0.05 % is that seed's luck.
CONVERGED = {"ci_handheld": dict(scale_vs_exact=0.02, scale=0.055, td_rms_ms=3.5, td_rms_mean_ms=2.0),
             "ci_real_imu_v1_02_tdp060": dict(scale_vs_exact=0.01, scale=0.0062, td_rms_ms=3.5, td_rms_mean_ms=3.5)}
START_ERRORS = [(0.05, 1.0, 0.04), (-0.05, 1.0, -0.04), (0.05, -1.0, -0.04), (-0.05, -1.0, 0.04)]
# The estimator's window (11 frames at 10 Hz) and the speed that makes it a
# moving start.
START_WINDOW_S = 1.1
START_MIN_SPEED = 0.1  # [m/s]


def moving_start_s(data, info):
    """Seconds after the first image at which the whole initial window, after
    the first motion, moves at START_MIN_SPEED or faster (ground truth)."""
    t, p = load_tum(data / "groundtruth.tum")
    speed = np.linalg.norm(np.gradient(p, t, axis=0), axis=1)
    t_first = info["first_frame_ns"] * 1e-9
    for end in np.arange(info["first_motion_s"] + START_WINDOW_S, info["duration_s"], 0.05):
        sel = (t >= t_first + end - START_WINDOW_S) & (t <= t_first + end)
        if speed[sel].min() >= START_MIN_SPEED:
            return float(end)
    pytest.fail("%s: the ground truth never moves at %.2f m/s for %.1f s" % (data, START_MIN_SPEED, START_WINDOW_S))


@pytest.mark.parametrize("bench, bounds", [("ci_handheld", HANDHELD), ("ci_real_imu_v1_02_tdp060", REAL_IMU)])
def test_starts_from_rest_and_tracks(benches, tmp_path, bench, bounds):
    data = benches[bench]
    summary, info, _ = run(data, tmp_path / "run")
    assert_start(summary, info, bounds)
    td_err = td_errors_after(tmp_path / "run", data, 5.0)
    print("td error after 5 s: RMS %.2f ms, max %.2f ms" % (1e3 * np.sqrt(np.mean(td_err ** 2)), 1e3 * td_err.max()))
    assert 1e3 * np.sqrt(np.mean(td_err ** 2)) < bounds["td_ms"]


# handheld_room seed 32 at -57 ms (a case of the tuning set of the start from
# rest, BENCHMARKS.md): it stands still for 2 s, so when the walk begins the
# window holds no landmark (nothing had parallax), and 0.55 s later 45 are
# triangulated at once from an estimate whose td is still 17 ms off (the
# onset search has had no landmark to choose by). 23 of them fail that first
# solve, which the divergence check took for "landmarks stopped fitting" and
# reset (in every run with the start's td moved by up to 0.3 us). Measured
# without the reset: first estimate 1.44 s before the first motion, coverage
# 0.981, ATE 0.0326 m, td RMS after 5 s 2.16 ms (without landmark copies
# 0.0434 m, the same to 0.1 mm with the start's td moved by -0.3..+0.3 us,
# and 2.20 ms). Bounds as above.
FIRST_MOTION_AFTER_REST = dict(delay_s=-1.19, coverage=0.966, ate_m=0.041, td_ms=2.7)


def test_first_landmarks_after_a_still_start_are_no_divergence(tmp_path):
    data = render(tmp_path, "handheld_room", seed=32, td=-0.057)
    summary, info, _ = run(data, tmp_path / "run")
    assert_start(summary, info, FIRST_MOTION_AFTER_REST)
    td_err = td_errors_after(tmp_path / "run", data, 5.0)
    td_rms = 1e3 * np.sqrt(np.mean(td_err ** 2))
    print("td error after 5 s: RMS %.2f ms, max %.2f ms" % (td_rms, 1e3 * td_err.max()))
    assert td_rms < FIRST_MOTION_AFTER_REST["td_ms"]


@pytest.mark.parametrize("bench", ["ci_handheld", "ci_real_imu_v1_02_tdp060"])
def test_estimator_forgets_an_uncertain_start(benches, tmp_path, bench):
    """Ground-truth starts in motion, exact and off by (scale, tilt, td): after
    10 s no reset, the scale as close to the truth as from the exact start,
    td within its bound."""
    data = benches[bench]
    with open(data / "info.yaml") as f:
        start = moving_start_s(data, yaml.safe_load(f))
    td_true = tio.read_sim_td(str(data / "td.csv"))["td_s"][0]
    bounds = CONVERGED[bench]

    def converged(name, error):
        # --init ground-truth starts from the YAML's td (0): the error takes it to the true td plus error[2].
        summary, _, _ = run(data, tmp_path / name, "--init", "ground-truth", "--init-after", "%.2f" % start,
                            "--init-error", "%.3f,%.2f,%.4f" % (error[0], error[1], td_true + error[2]))
        assert summary["resets"] == 0, (name, summary["reset_reasons"])
        scale = sim3_scale_after(tmp_path / name, data, 10.0)
        td_err = td_errors_after(tmp_path / name, data, 10.0)
        td_rms = 1e3 * np.sqrt(np.mean(td_err ** 2))
        print("%s start %s at %.2f s: scale after 10 s %.4f, td RMS %.2f ms, max %.2f ms" % (
            bench, name, start, scale, td_rms, 1e3 * td_err.max()))
        assert td_rms < bounds["td_rms_ms"], (name, td_rms)
        return scale, td_rms

    exact, td_rms_exact = converged("exact", (0.0, 0.0, 0.0))
    assert abs(exact - 1.0) < bounds["scale"], exact
    td_rms_all = [td_rms_exact]
    for i, error in enumerate(START_ERRORS):
        scale, td_rms = converged("off%d" % i, error)
        td_rms_all.append(td_rms)
        assert abs(scale - exact) < bounds["scale_vs_exact"], (error, scale, exact)
    assert np.mean(td_rms_all) < bounds["td_rms_mean_ms"], td_rms_all
