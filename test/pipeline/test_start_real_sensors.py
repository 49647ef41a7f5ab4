"""td_vio_run from the initialiser on the unkind benches, as a user runs it: a
handheld recording (consumer IMU with duplicate and reordered stamps, 640x360
pinhole, irregular 20 Hz frames, plain room, -45 ms) and a flight with the
RECORDED EuRoC IMU (V1_02, +60 ms). Each run must start from rest before the
first motion, cover the rest without a reset, and keep ATE and td near their
measured values. A start that is off (5 % scale, 1 deg tilt, td 40 ms beyond
the truth) must converge in the window within 10 s.

The bounds are the measured values (deterministic runs) with the margin given
by each constant's comment."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "scripts"))

from td_vio_eval import io as tio  # noqa: E402
RUNNER = REPO / ".ws" / "devel" / "lib" / "td_vio" / "td_vio_run"
SIMULATE = REPO / "scripts" / "td_vio_simulate"


def render(root, scenario):
    out = root / scenario
    env = dict(os.environ, PATH="/usr/bin:/bin:" + os.environ.get("PATH", ""))
    subprocess.run(["/usr/bin/python3", str(SIMULATE), "--scenario", str(REPO / "config" / "sim" / (scenario + ".yaml")),
                    "--seed", "0", "--out", str(out), "--no-asl", "--quiet"], check=True, env=env)
    return out


def run(data, out, *extra):
    if not RUNNER.exists():
        pytest.fail("td_vio_run not built (%s): run scripts/setup.sh first" % RUNNER)
    p = subprocess.run([str(RUNNER), "--config", str(data / "vins_config.yaml"), "--bag", str(data / "sim.bag"),
                        "--out", str(out), "--gt", str(data / "groundtruth.tum")] + list(extra),
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    with open(out / "summary.json") as f:
        summary = json.load(f)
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
# before the first motion, coverage 0.975, ATE 0.0151 m, td RMS after 5 s
# 4.08 ms; recorded-IMU flight 1.03 s before take-off, 0.975, 0.0401 m,
# 3.35 ms. Bounds: the delay plus 0.25 s (one initialiser attempt interval
# and a frame: a start that waits for the first motion fails), coverage
# 0.015 below (0.3 s of the 20 s clip), ATE and td RMS 25 % above (a
# deterministic run; 25 % leaves room for compiler and platform differences,
# and an estimator that is 1.5x worse fails).
HANDHELD = dict(delay_s=-0.85, coverage=0.960, ate_m=0.0189, td_ms=5.1)
REAL_IMU = dict(delay_s=-0.78, coverage=0.960, ate_m=0.050, td_ms=4.2)
# From the perturbed start (5 % scale, 1 deg tilt, td 40 ms beyond the truth),
# measured after 10 s: handheld scale error 1.8 %, largest td error 9.8 ms;
# recorded-IMU flight 1.6 %, 8.4 ms. Bounds 25 % above.
CONVERGED = {"ci_handheld": dict(scale=0.0225, td_ms=12.3), "ci_real_imu_v1_02_tdp060": dict(scale=0.020, td_ms=10.4)}


@pytest.mark.parametrize("bench, bounds", [("ci_handheld", HANDHELD), ("ci_real_imu_v1_02_tdp060", REAL_IMU)])
def test_starts_from_rest_and_tracks(benches, tmp_path, bench, bounds):
    data = benches[bench]
    summary, info, _ = run(data, tmp_path / "run")
    assert_start(summary, info, bounds)
    td_err = td_errors_after(tmp_path / "run", data, 5.0)
    print("td error after 5 s: RMS %.2f ms, max %.2f ms" % (1e3 * np.sqrt(np.mean(td_err ** 2)), 1e3 * td_err.max()))
    assert 1e3 * np.sqrt(np.mean(td_err ** 2)) < bounds["td_ms"]


@pytest.mark.parametrize("bench", ["ci_handheld", "ci_real_imu_v1_02_tdp060"])
def test_estimator_converges_from_an_uncertain_start(benches, tmp_path, bench):
    """From the ground truth with 5 % more scale, a 1 deg tilt against gravity
    and td 40 ms beyond the true offset: after 10 s the window's scale and td
    are as close as in a run from the initialiser, without a reset."""
    data = benches[bench]
    td_true = tio.read_sim_td(str(data / "td.csv"))["td_s"][0]
    # --init ground-truth starts from the YAML's td (0): the error takes it to true td + 40 ms.
    summary, info, _ = run(data, tmp_path / "run", "--init", "ground-truth",
                           "--init-error", "0.05,1.0,%.4f" % (td_true + 0.04))
    assert summary["resets"] == 0, summary["reset_reasons"]
    scale = sim3_scale_after(tmp_path / "run", data, 10.0)
    td_err = td_errors_after(tmp_path / "run", data, 10.0)
    print("%s: scale after 10 s %.4f, td error after 10 s: max %.2f ms" % (bench, scale, 1e3 * td_err.max()))
    assert abs(scale - 1.0) < CONVERGED[bench]["scale"]
    assert 1e3 * td_err.max() < CONVERGED[bench]["td_ms"]
