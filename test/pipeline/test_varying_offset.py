"""The paper's central case: a camera-IMU offset that varies (40 +- 25 ms, a
12 s sinusoid with 1 ms jitter) on a 20 s V1_01-like flight. td_vio's
per-frame td_k follows it; one td for the window (single) cannot, and its
trajectory suffers. Bounds are the measured values of these deterministic
runs (seed 0) with 25 % margin; the single-td run must stay clearly worse."""
import json
import os
import subprocess
from pathlib import Path

import pytest

from td_vio_eval import metrics as tm
from td_vio_eval.runner import find_runner
from td_vio_eval import trajectory_io as tio

REPO = Path(__file__).resolve().parents[2]
RUNNER = Path(find_runner())
SCENARIO = "ci_v1_01_gs_td_sin40"
# Measured (default sigma_o 0.0025): per-frame ATE 0.0100 m, td RMS from 5 s
# after the first estimate 3.42 ms, coverage 0.968 (a start from rest 0.59 s
# after the first image); single td 0.029 m, 12.5 ms. With sigma_o 0.005
# (for offsets that swing like this one): 0.0085 m, 1.78 ms.
PER_FRAME = dict(ate_m=0.0125, td_rms_ms=4.3, coverage=0.953)


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    out = tmp_path_factory.mktemp("varying") / SCENARIO
    env = dict(os.environ, PATH="/usr/bin:/bin:" + os.environ.get("PATH", ""))
    subprocess.run(["/usr/bin/python3", str(REPO / "scripts" / "td_vio_simulate"), "--scenario",
                    str(REPO / "config" / "sim" / (SCENARIO + ".yaml")), "--seed", "0", "--out", str(out), "--no-asl",
                    "--quiet"], check=True, env=env)
    return out


def run(data, out, mode):
    if not RUNNER.exists():
        pytest.fail("td_vio_run not built (%s): run scripts/setup.sh first" % RUNNER)
    p = subprocess.run([str(RUNNER), "--config", str(data / "vins_config.yaml"), "--bag", str(data / "sim.bag"),
                        "--out", str(out), "--gt", str(data / "groundtruth.tum"), "--td-mode", mode],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    summary = json.loads((out / "summary.json").read_text())
    td = tm.td_errors(tio.read_td_bias(str(out / "td_bias.csv")), tio.read_sim_td(str(data / "td.csv")), settle_s=5.0)
    print("%s: ATE %.4f m, td RMS after 5 s %.2f ms (max %.2f), coverage %.3f, resets %d" % (
        mode, summary["ate_m"], td["rmse_ms"], td["max_abs_ms"], summary["coverage"], summary["resets"]))
    return summary, td["rmse_ms"]


def test_per_frame_td_follows_a_varying_offset(flight, tmp_path):
    summary, td_rms = run(flight, tmp_path / "per-frame", "per-frame")
    assert summary["resets"] == 0, summary["reset_reasons"]
    assert summary["coverage"] > PER_FRAME["coverage"]
    assert summary["ate_m"] < PER_FRAME["ate_m"]
    assert td_rms < PER_FRAME["td_rms_ms"]
    single, single_td_rms = run(flight, tmp_path / "single", "single")
    # One td for the window lags the sinusoid: measured 3.7x the td error and 2.9x the ATE.
    assert single_td_rms > 3.0 * td_rms
    assert single["ate_m"] > 2.0 * summary["ate_m"]
