"""Paths and writers shared by td_vio's evaluation tests (a module of its own: the name
`conftest` is shared by every test folder)."""
import os
from pathlib import Path

import numpy as np

from td_vio_eval.runner import find_runner

REPO = Path(__file__).resolve().parents[2]

RUNNER = Path(find_runner())
SHARED = Path(os.environ.get("TD_VIO_SHARED_DATA", REPO / ".." / "shared" / "data")).resolve()
V1_01_GT = REPO / "test" / "data" / "euroc_v1_01" / "state_groundtruth.csv"
# The 20 s CI flight with a +60 ms offset, cut to 10 s: enough for the initialiser and a few
# seconds of estimation, and rendered in about 6 s.
SIM_CASE = "ci_v1_01_gs_tdp060"
SIM_SECONDS = 10


def write_vins_csv(path, t, p, q_wxyz, v=None):
    """VINS-Mono's vins_result_no_loop.csv layout (ns stamp, 5 decimals, trailing comma)."""
    v = np.zeros_like(p) if v is None else v
    with open(path, "w") as f:
        for i in range(len(t)):
            ns = int(round(t[i] * 1e9))
            vals = list(p[i]) + list(q_wxyz[i]) + list(v[i])
            f.write(f"{ns}," + ",".join(f"{x:.5f}" for x in vals) + ",\n")


def write_tum(path, t, p, q_wxyz):
    with open(path, "w") as f:
        f.write("# timestamp tx ty tz qx qy qz qw\n")
        for i in range(len(t)):
            w, x, y, z = q_wxyz[i]
            f.write(f"{t[i]:.9f} {p[i, 0]:.9f} {p[i, 1]:.9f} {p[i, 2]:.9f} {x:.9f} {y:.9f} {z:.9f} {w:.9f}\n")


