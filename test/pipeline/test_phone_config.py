"""A VINS-Mono YAML of a phone as users ship it: rolling shutter
(rolling_shutter 1, 30 ms readout), an unknown camera-IMU rotation
(estimate_extrinsic 2, no extrinsicRotation and no extrinsicTranslation key,
so both start from identity and zero as in VINS-Mono), a +60 ms offset and
fast hand-held motion (simulated phone bench, 20 s, motion blur, exposure
changes). td_vio must run it unchanged: start as early as with the
calibration held, calibrate the rotation on its own, and track.

Measured (seed 0, deterministic runs): first estimate 2.90 s after the first
image with and without the calibration, coverage 0.855, rotation 0.09 deg
and translation 8.9 mm from the truth, ATE 0.1280 m against 0.0698 m held
(1.83x). Without landmark copies: 0.13 deg, 8.0 mm, 0.1356 m against
0.0891 m (1.52x); the same YAML with td moved by +-0.1 us: 0.134-0.136 m,
8.0 mm; with an extrinsicTranslation key (the initialiser starts from it)
9.9 mm when it is exact and 9.4 mm when 3 cm off. Bounds: rotation 0.5 deg
and first estimate and coverage as the held run's (the goals); translation
1.2 cm (above the 9.9 mm of those runs) and the ATE ratio 2.3x (25 % above
the measured)."""
import os
import re
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest

from runner_helpers import run_td_vio

REPO = Path(__file__).resolve().parents[2]
SIMULATE = REPO / "scripts" / "td_vio_simulate"
MATRIX = r"%s: !!opencv-matrix\s*rows: \d+\s*cols: \d+\s*dt: d\s*data: \[[^\]]*\]"


@pytest.fixture(scope="module")
def phone(tmp_path_factory):
    out = tmp_path_factory.mktemp("phone") / "phone_synthetic_rs30_td60"
    env = dict(os.environ, PATH="/usr/bin:/bin:" + os.environ.get("PATH", ""))
    subprocess.run(["/usr/bin/python3", str(SIMULATE), "--scenario",
                    str(REPO / "config" / "sim" / "phone_synthetic_rs30_td60.yaml"), "--seed", "0",
                    "--duration", "20", "--out", str(out), "--no-asl", "--quiet"], check=True, env=env)
    return out


def run(data, config, out):
    summary, p = run_td_vio(config, data / "sim.bag", out, data / "groundtruth.tum", timeout=900)
    return summary, p.stdout


def test_phone_yaml_with_unknown_extrinsics_runs_unchanged(phone, tmp_path):
    rendered = (phone / "vins_config.yaml").read_text()
    assert re.search(r"^rolling_shutter: 1", rendered, re.M), "the phone bench renders a rolling shutter"
    fs = cv2.FileStorage(str(phone / "vins_config.yaml"), cv2.FILE_STORAGE_READ)
    R_b_c, p_b_c = fs.getNode("extrinsicRotation").mat(), fs.getNode("extrinsicTranslation").mat().flatten()
    text = re.sub(MATRIX % "extrinsicRotation", "", rendered)
    text = re.sub(MATRIX % "extrinsicTranslation", "", text)
    text = re.sub(r"estimate_extrinsic: \d", "estimate_extrinsic: 2", text)
    assert "extrinsicRotation" not in text and "extrinsicTranslation" not in text
    config = tmp_path / "vins_config.yaml"
    config.write_text(text)

    held, _ = run(phone, phone / "vins_config.yaml", tmp_path / "held")
    summary, stdout = run(phone, config, tmp_path / "calibrated")
    assert "extrinsic estimated (estimate_extrinsic 2)" in stdout, stdout
    fs = cv2.FileStorage(str(tmp_path / "calibrated" / "extrinsic_parameter.csv"), cv2.FILE_STORAGE_READ)
    R_est, p_est = fs.getNode("extrinsicRotation").mat(), fs.getNode("extrinsicTranslation").mat().flatten()
    rot_err = np.degrees(np.arccos(np.clip((np.trace(R_b_c.T @ R_est) - 1.0) / 2.0, -1.0, 1.0)))
    trans_err = np.linalg.norm(p_est - p_b_c)
    print("phone, estimate_extrinsic 2: rotation %.2f deg, translation %.1f mm off; first estimate %.2f s (held %.2f), "
          "coverage %.3f (held %.3f), ATE %.4f m (held %.4f, %.2fx)" % (
              rot_err, 1e3 * trans_err, summary["time_to_first_estimate_s"], held["time_to_first_estimate_s"],
              summary["coverage"], held["coverage"], summary["ate_m"], held["ate_m"], summary["ate_m"] / held["ate_m"]))
    assert summary["resets"] == 0, summary["reset_reasons"]
    assert summary["time_to_first_estimate_s"] < held["time_to_first_estimate_s"] + 0.5
    assert summary["coverage"] > held["coverage"] - 0.01
    assert rot_err < 0.5
    assert trans_err < 0.012
    assert summary["ate_m"] < 2.3 * held["ate_m"]
