"""Readers for the files td_vio's evaluation consumes.

Trajectories: VINS-Mono's vins_result_no_loop.csv (t_ns,px,py,pz,qw,qx,qy,qz,vx,vy,vz, with a
trailing comma, no header), EuRoC ASL csv (state_groundtruth_estimate0/data.csv: same leading
columns, '#' header, optionally velocity and biases) and TUM text (t x y z qx qy qz qw). Tables
with a '#name,name,...' header: td_vio_run's td_bias.csv and timing.csv, the simulator's td.csv.

Every error is an InputError naming the file and, for content errors, the line.
"""
import math
import os

import numpy as np


class InputError(Exception):
    """A missing, empty or malformed input file; str() names the file (and line)."""


def _where(path, lineno=None):
    return f"{path}:{lineno}" if lineno is not None else str(path)


def _open_lines(path):
    if not os.path.exists(path):
        raise InputError(f"{path}: no such file")
    if os.path.isdir(path):
        raise InputError(f"{path}: is a directory, expected a file")
    try:
        with open(path, "r", encoding="utf-8") as f:
            return f.read().splitlines()
    except UnicodeDecodeError as e:
        raise InputError(f"{path}: not a text file ({e.reason} at byte {e.start})") from None


def _floats(path, lineno, fields, what):
    out = []
    for i, s in enumerate(fields):
        s = s.strip()
        try:
            v = float(s)
        except ValueError:
            raise InputError(f"{_where(path, lineno)}: field {i + 1} of {what} is not a number: {s!r}") from None
        if not math.isfinite(v):
            raise InputError(f"{_where(path, lineno)}: field {i + 1} of {what} is not finite: {s!r}")
        out.append(v)
    return out


class Trajectory:
    """Poses (and what else the file had) sorted by time; stamps in seconds."""

    def __init__(self, path, fmt, t, p, q_wxyz, v=None, bg=None, ba=None, lines=None):
        self.path, self.format = path, fmt
        self.t, self.p, self.q_wxyz = t, p, q_wxyz
        self.v, self.bg, self.ba = v, bg, ba
        self.lines = lines  # source line of each pose, for messages

    def __len__(self):
        return len(self.t)

    def to_evo(self, name=None):
        from evo.core.trajectory import PoseTrajectory3D
        return PoseTrajectory3D(positions_xyz=self.p.copy(), orientations_quat_wxyz=self.q_wxyz.copy(),
                                timestamps=self.t.copy(), meta={"name": name or os.path.basename(self.path)})


def detect_format(path, lines):
    """'csv' (VINS-Mono result or EuRoC ASL: comma separated, ns stamps, qw first) or 'tum'."""
    for line in lines:
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        return "csv" if "," in s else "tum"
    raise InputError(f"{path}: empty file (no data lines)")


def read_trajectory(path):
    """Reads a VINS-Mono csv, EuRoC ASL csv or TUM file (format from the content)."""
    lines = _open_lines(path)
    fmt = detect_format(path, lines)
    rows, linenos = [], []
    width = None
    for lineno, line in enumerate(lines, start=1):
        s = line.strip()
        if not s or s.startswith("#") or s.startswith("%"):
            continue
        if fmt == "csv":
            fields = s.split(",")
            if fields and fields[-1].strip() == "":
                fields = fields[:-1]  # VINS-Mono's trailing comma
        else:
            fields = s.split()
        need = 8
        if len(fields) < need:
            raise InputError(f"{_where(path, lineno)}: {len(fields)} fields, a {fmt.upper()} pose needs at least {need}"
                             + (" (t x y z qx qy qz qw)" if fmt == "tum" else " (t_ns,px,py,pz,qw,qx,qy,qz,...)"))
        if fmt == "tum" and len(fields) != 8:
            raise InputError(f"{_where(path, lineno)}: {len(fields)} fields, a TUM line has 8 (t x y z qx qy qz qw)")
        if width is None:
            width = len(fields)
        elif len(fields) != width:
            raise InputError(f"{_where(path, lineno)}: {len(fields)} fields, earlier lines have {width}")
        vals = _floats(path, lineno, fields, "the pose")
        rows.append(vals)
        linenos.append(lineno)
    if not rows:
        raise InputError(f"{path}: empty file (no data lines)")
    a = np.array(rows, dtype=np.float64)
    if fmt == "csv":
        # VINS-Mono and EuRoC write integer nanoseconds; parse the stamp exactly.
        t = np.array([_stamp_ns_to_s(path, n, lines[n - 1].split(",")[0]) for n in linenos])
        p = a[:, 1:4]
        q = a[:, 4:8]
    else:
        t = a[:, 0]
        p = a[:, 1:4]
        q = a[:, [7, 4, 5, 6]]
    norms = np.linalg.norm(q, axis=1)
    bad = np.nonzero(np.abs(norms - 1.0) > 1e-2)[0]
    if len(bad):
        i = bad[0]
        raise InputError(f"{_where(path, linenos[i])}: quaternion norm {norms[i]:.4f}, expected 1 "
                         f"({'qw qx qy qz after the position' if fmt == 'csv' else 'qx qy qz qw last'})")
    q = q / norms[:, None]
    dt = np.diff(t)
    bad = np.nonzero(dt <= 0)[0]
    if len(bad):
        i = bad[0] + 1
        raise InputError(f"{_where(path, linenos[i])}: time {t[i]:.9f} s is not after the previous line's {t[i - 1]:.9f} s")
    v = bg = ba = None
    if fmt == "csv" and a.shape[1] >= 11:
        v = a[:, 8:11]
    if fmt == "csv" and a.shape[1] >= 17:
        bg, ba = a[:, 11:14], a[:, 14:17]  # EuRoC ASL: b_w then b_a
    return Trajectory(path, fmt, t, p, q, v=v, bg=bg, ba=ba, lines=np.array(linenos))


def _stamp_ns_to_s(path, lineno, field):
    s = field.strip()
    if s.isdigit():
        n = int(s)
        if n < 10**12:
            raise InputError(f"{_where(path, lineno)}: stamp {s} is not in nanoseconds (csv trajectories use ns)")
        return n // 10**9 + (n % 10**9) * 1e-9
    raise InputError(f"{_where(path, lineno)}: stamp {s!r} is not an integer number of nanoseconds")


def read_table(path, required):
    """Reads a csv with a '#a,b,c' header into {name: float array}; `required` names must be there."""
    lines = _open_lines(path)
    header, header_line = None, None
    cols = None
    rows, linenos = [], []
    for lineno, line in enumerate(lines, start=1):
        s = line.strip()
        if not s:
            continue
        if header is None:
            if not s.startswith("#"):
                raise InputError(f"{_where(path, lineno)}: expected a '#name,name,...' header line, got {s[:60]!r}")
            header = [h.strip() for h in s[1:].split(",")]
            header_line = lineno
            missing = [r for r in required if r not in header]
            if missing:
                raise InputError(f"{_where(path, lineno)}: header lacks column(s) {', '.join(missing)} "
                                 f"(has {', '.join(header)})")
            cols = [header.index(r) for r in required]
            continue
        if s.startswith("#"):
            continue
        fields = s.split(",")
        if fields[-1].strip() == "" and len(fields) == len(header) + 1:
            fields = fields[:-1]
        if len(fields) != len(header):
            raise InputError(f"{_where(path, lineno)}: {len(fields)} fields, the header (line {header_line}) "
                             f"has {len(header)}")
        rows.append(_floats(path, lineno, [fields[c] for c in cols], "the row"))
        linenos.append(lineno)
    if header is None or not rows:
        raise InputError(f"{path}: empty file (no data lines)")
    a = np.array(rows, dtype=np.float64)
    out = {name: a[:, i] for i, name in enumerate(required)}
    out["_lines"] = np.array(linenos)
    return out


def read_td_bias(path):
    """td_vio_run's td_bias.csv: stamp_s, t_corrected_s, td_s, accelerometer and gyroscope biases."""
    cols = ["stamp_s", "t_corrected_s", "td_s", "bax", "bay", "baz", "bgx", "bgy", "bgz"]
    return read_table(path, cols)


def read_timing(path):
    """td_vio_run's timing.csv: per estimated frame, solve and marginalisation time in ms."""
    return read_table(path, ["stamp_s", "solve_ms", "marginalization_ms", "iterations"])


def read_sim_td(path):
    """The simulator's td.csv. The td a td_vio estimate should reach is the middle row's capture
    time minus the recorded stamp: the clock offset plus half the rolling-shutter readout."""
    d = read_table(path, ["stamp_ns", "t_first_row_ns", "t_mid_row_ns", "td_s"])
    # Re-parse the ns columns exactly: float64 loses the last digits of 19-digit stamps.
    lines = _open_lines(path)
    header = [h.strip() for h in lines[0].strip()[1:].split(",")] if lines and lines[0].startswith("#") else None
    i_st, i_mid = header.index("stamp_ns"), header.index("t_mid_row_ns")
    stamp, mid = [], []
    for n in d["_lines"]:
        f = lines[n - 1].split(",")
        try:
            stamp.append(int(f[i_st]))
            mid.append(int(f[i_mid]))
        except ValueError:
            raise InputError(f"{_where(path, n)}: stamp_ns and t_mid_row_ns must be integer nanoseconds") from None
    stamp = np.array(stamp, dtype=np.int64)
    mid = np.array(mid, dtype=np.int64)
    return {"stamp_s": stamp // 10**9 + (stamp % 10**9) * 1e-9, "td_s": (mid - stamp) * 1e-9,
            "td_clock_s": d["td_s"]}
