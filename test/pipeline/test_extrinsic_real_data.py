"""estimate_extrinsic on the real EuRoC calibration run (real IMU, real
AprilGrid detections as VINS-Mono features), from td_vio's initialiser: the
YAML's extrinsics turned by 5 deg and moved by 3 cm (estimate_extrinsic 1),
and with no rotation at all (2). Each must end near EuRoC's calibration and
track as well as the run that holds it.

Measured (deterministic runs): both end 0.26 deg and 8.2 mm from the
calibration, ATE 0.0119 m against 0.0118 m with the calibration held, first
estimate 2.50 s after the first image in all three (without landmark copies
0.20 deg, 7.9 mm, 0.012 m against 0.013 m)."""
import os
import re
from pathlib import Path

import cv2
import numpy as np
import pytest

from runner_helpers import run_td_vio

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / "config" / "euroc" / "euroc_config_td.yaml"
DATA = Path(os.environ.get("TD_VIO_SHARED_DATA", REPO / ".." / "shared" / "data")).resolve() / "euroc_imu_april"
MATRIX = r"%s: !!opencv-matrix\s*rows: \d+\s*cols: \d+\s*dt: d\s*data: \[[^\]]*\]"


def calibration():
    fs = cv2.FileStorage(str(CONFIG), cv2.FILE_STORAGE_READ)
    return fs.getNode("extrinsicRotation").mat(), fs.getNode("extrinsicTranslation").mat().flatten()


def opencv_matrix(name, m):
    rows, cols = m.shape if m.ndim == 2 else (m.size, 1)
    return "%s: !!opencv-matrix\n   rows: %d\n   cols: %d\n   dt: d\n   data: [%s]" % (
        name, rows, cols, ", ".join("%.12g" % v for v in m.flatten()))


def perturbed_config(path, mode, rot_deg, trans_m, drop_rotation):
    R, p = calibration()
    axis = np.array([1.0, 2.0, -1.0]) / np.sqrt(6.0)
    dR, _ = cv2.Rodrigues(axis * np.radians(rot_deg))
    text = CONFIG.read_text()
    text = re.sub(MATRIX % "extrinsicRotation", "" if drop_rotation else opencv_matrix("extrinsicRotation", R @ dR), text)
    text = re.sub(MATRIX % "extrinsicTranslation",
                  opencv_matrix("extrinsicTranslation", p + trans_m * np.array([1.0, -1.0, 1.0]) / np.sqrt(3.0)), text)
    text = re.sub(r"estimate_extrinsic: \d", "estimate_extrinsic: %d" % mode, text)
    path.write_text(text)
    return path


def run(config, out):
    summary, p = run_td_vio(config, DATA / "april_c0.bag", out, DATA / "gt.tum")
    return summary, p.stdout


@pytest.fixture(scope="module")
def held(tmp_path_factory):
    summary, _ = run(CONFIG, tmp_path_factory.mktemp("held"))
    return summary


@pytest.mark.parametrize("mode", [1, 2])
def test_extrinsics_found_on_the_real_calibration_run(held, tmp_path, mode):
    config = perturbed_config(tmp_path / "vins_config.yaml", mode, 5.0 if mode == 1 else 0.0, 0.03, mode == 2)
    if mode == 2:
        assert "extrinsicRotation" not in config.read_text()
    summary, stdout = run(config, tmp_path / "out")
    assert "extrinsic estimated (estimate_extrinsic %d)" % mode in stdout, stdout
    fs = cv2.FileStorage(str(tmp_path / "out" / "extrinsic_parameter.csv"), cv2.FILE_STORAGE_READ)
    R_est, p_est = fs.getNode("extrinsicRotation").mat(), fs.getNode("extrinsicTranslation").mat().flatten()
    R, p = calibration()
    rot_err = np.degrees(np.arccos(np.clip((np.trace(R.T @ R_est) - 1.0) / 2.0, -1.0, 1.0)))
    trans_err = np.linalg.norm(p_est - p)
    print("estimate_extrinsic %d: rotation %.2f deg, translation %.1f mm from the calibration; ATE %.4f m (held %.4f), "
          "first estimate %.2f s (held %.2f)" % (mode, rot_err, 1e3 * trans_err, summary["ate_m"], held["ate_m"],
                                                  summary["time_to_first_estimate_s"],
                                                  held["time_to_first_estimate_s"]))
    assert summary["resets"] == 0, summary["reset_reasons"]
    assert rot_err < 0.5
    assert trans_err < 0.01
    assert summary["ate_m"] < 1.2 * held["ate_m"]
    assert summary["time_to_first_estimate_s"] < held["time_to_first_estimate_s"] + 0.5
    assert summary["coverage"] > held["coverage"] - 0.01
