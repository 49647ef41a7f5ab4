"""The recorded IMU of a real EuRoC flight (ADIS16448, 200 Hz, same clock as
the ground truth) and its cam0 image stamps, and the check that the recorded
gyro belongs to the trajectory it is paired with."""
import functools

import numpy as np

from .paths import euroc_gt_csv, euroc_imu_dir

# A real flight's gyro against its ground-truth spline: best shift within
# +-1 ms, 0.06-0.10 rad/s RMS (vibration, noise, bias drift), correlation
# above 0.95. Another flight, a wrong frame or a shifted clock fails clearly.
GYRO_CHECK_MAX_SHIFT = 0.005        # s
GYRO_CHECK_MAX_RMS = 0.2            # rad/s, after removing the mean (the bias)
GYRO_CHECK_MIN_CORRELATION = 0.8
GYRO_CHECK_SEARCH = 0.1             # s, shifts searched on either side


def _read_ns_csv(path, usecols):
    """Integer ns stamps from column 0 (as float64 they would round to 256 ns)
    and float columns `usecols`."""
    ns = np.loadtxt(path, delimiter=",", comments="#", usecols=0, dtype=np.int64, ndmin=1)
    values = np.loadtxt(path, delimiter=",", comments="#", usecols=usecols, ndmin=2)
    return ns, values


@functools.lru_cache(maxsize=4)
def _load_imu(path):
    ns, v = _read_ns_csv(path, (1, 2, 3, 4, 5, 6))
    if np.any(np.diff(ns) <= 0):
        raise ValueError("%s: IMU stamps are not strictly increasing" % path)
    return ns, v[:, 0:3], v[:, 3:6]


def load_imu(sequence):
    """ns (int64), gyro (N,3) rad/s, acc (N,3) m/s^2 of the flight's imu0.csv."""
    ns, gyro, acc = _load_imu(str(euroc_imu_dir(sequence) / "imu0.csv"))
    return ns.copy(), gyro.copy(), acc.copy()


def load_cam0_stamps(sequence):
    path = euroc_imu_dir(sequence) / "cam0_timestamps.txt"
    ns = np.loadtxt(path, dtype=np.int64, comments="#", ndmin=1)
    if np.any(np.diff(ns) <= 0):
        raise ValueError("%s: cam0 stamps are not strictly increasing" % path)
    return ns


def gt_biases(sequence, ns, t_ref_ns):
    """The ground truth's estimated gyro and accelerometer biases interpolated
    at stamps `ns`, or zeros when the sequence has no EuRoC csv ground truth."""
    path = euroc_gt_csv(sequence)
    ns = np.asarray(ns, np.int64)
    if path is None:
        return np.zeros((len(ns), 3)), np.zeros((len(ns), 3))
    gt_ns, v = _read_ns_csv(path, tuple(range(11, 17)))
    t_gt = (gt_ns - t_ref_ns) * 1e-9
    t = (ns - t_ref_ns) * 1e-9
    b = np.column_stack([np.interp(t, t_gt, v[:, a]) for a in range(6)])
    return b[:, 0:3], b[:, 3:6]


def check_gyro(trajectory, imu_ns, gyro, sequence):
    """Compare the recorded gyro with the trajectory spline's body rate.

    Returns dict(shift_ms, rms, correlation): the shift s that best aligns
    gyro(t) with omega_b(t + s) (normalised cross-correlation over +-100 ms,
    parabolic peak), the RMS of |gyro - omega_b| at zero shift after removing
    the mean difference (the bias), and the peak correlation. Raises ValueError
    naming the sequence when they do not look like the same flight."""
    T = trajectory
    t = (np.asarray(imu_ns, np.int64) - T.t_ref_ns) * 1e-9
    gyro = np.asarray(gyro, float)
    step = 0.001
    grid = np.arange(t[0] - GYRO_CHECK_SEARCH - 2 * step, t[-1] + GYRO_CHECK_SEARCH + 2 * step, step)
    _, omega = T.rot.eval(grid, with_rate=True)
    g_c = gyro - gyro.mean(axis=0)
    g_norm = np.sqrt(np.sum(g_c ** 2))
    n_side = int(round(GYRO_CHECK_SEARCH / step))
    shifts = np.arange(-n_side, n_side + 1) * step
    corr = np.empty(len(shifts))
    for i, s in enumerate(shifts):
        w = np.column_stack([np.interp(t + s, grid, omega[:, a]) for a in range(3)])
        w -= w.mean(axis=0)
        corr[i] = np.sum(g_c * w) / max(g_norm * np.sqrt(np.sum(w ** 2)), 1e-12)
    k = int(np.argmax(corr))
    frac = 0.0
    if 0 < k < len(corr) - 1:
        den = corr[k - 1] - 2 * corr[k] + corr[k + 1]
        frac = 0.5 * (corr[k - 1] - corr[k + 1]) / den if den < 0 else 0.0
    shift = shifts[k] + frac * step
    w0 = np.column_stack([np.interp(t, grid, omega[:, a]) for a in range(3)])
    e = gyro - w0
    e -= e.mean(axis=0)
    rms = float(np.sqrt(np.mean(np.sum(e ** 2, axis=1))))
    result = dict(shift_ms=float(shift * 1e3), rms=rms, correlation=float(corr[k]))
    if (abs(shift) > GYRO_CHECK_MAX_SHIFT or rms > GYRO_CHECK_MAX_RMS
            or corr[k] < GYRO_CHECK_MIN_CORRELATION):
        edge = " (the edge of the search)" if k in (0, len(corr) - 1) else ""
        raise ValueError(
            "recorded IMU of %s does not match its ground-truth trajectory: best gyro time "
            "shift %+.1f ms%s (allowed +-%.0f ms), RMS difference %.3f rad/s after removing the "
            "mean (allowed %.2f), correlation %.2f (needs %.2f); wrong sequence, frame or clock?"
            % (sequence, shift * 1e3, edge, GYRO_CHECK_MAX_SHIFT * 1e3, rms, GYRO_CHECK_MAX_RMS,
               corr[k], GYRO_CHECK_MIN_CORRELATION))
    return result
