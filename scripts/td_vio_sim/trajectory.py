"""Body (IMU) trajectories: EuRoC ground truth fitted by a C^4 spline on
R^3 x SO(3), or synthetic phone-like motion fitted the same way.

Times inside a Trajectory are float seconds relative to `t_ref_ns` (an absolute
EuRoC-style nanosecond stamp), which keeps float64 resolution well below 1 ns.
"""
import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from . import so3
from .paths import euroc_gt_file
from .spline import PositionSpline, RotationSpline, UniformBasis

GRAVITY_DEFAULT = 9.81


def load_tum(path):
    data = np.loadtxt(path, comments="#")
    if data.ndim != 2 or data.shape[1] != 8:
        raise ValueError("%s: expected TUM lines 't x y z qx qy qz qw'" % path)
    return data[:, 0], data[:, 1:4], data[:, 4:8]


class Trajectory:
    """Pose, velocity, acceleration and body rate of the body frame, from splines."""

    def __init__(self, t_ref_ns, pos, rot, t_begin, t_end, name=""):
        self.t_ref_ns = int(t_ref_ns)
        self.pos, self.rot = pos, rot
        self.t_begin, self.t_end = float(t_begin), float(t_end)
        self.name = name

    @property
    def duration(self):
        return self.t_end - self.t_begin

    def pose(self, t):
        """R_w_b (N,3,3), p_w_b (N,3) at relative times t."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        R_w_b, _ = self.rot.eval(t)
        return R_w_b, self.pos.eval(t)

    def kinematics(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        R_w_b, omega_b = self.rot.eval(t, with_rate=True)
        return dict(R_w_b=R_w_b, p_w_b=self.pos.eval(t), v_w=self.pos.eval(t, 1),
                    a_w=self.pos.eval(t, 2), omega_b=omega_b)


def _fit(t_samples, p_samples, R_at, t_begin, t_end, knot_dt, degree=5):
    # The spline reaches half a second beyond the window so that its ends (where
    # the fit is least constrained) are never used.
    pad = 0.5
    t0 = t_begin - pad
    n_seg = int(np.ceil((t_end + pad - t0) / knot_dt))
    basis = UniformBasis(t0, knot_dt, n_seg, degree)
    sel = (t_samples >= basis.t0) & (t_samples <= basis.t_end)
    pos = PositionSpline.fit(basis, t_samples[sel], p_samples[sel])
    rot = RotationSpline.fit(basis, R_at)
    return pos, rot


def _hold_leading_standstill(t, p, q, pos_tol=0.02, rot_tol=np.radians(1.0), blend=0.5):
    """EuRoC sequences start with the MAV standing on the ground, but the
    ground truth wobbles there by millimetres and ~0.05 deg (up to 0.03 rad/s
    of apparent rotation), which would put false motion into the IMU just
    where estimators initialise from a standstill. Hold the pose exactly still
    until shortly before take-off (first deviation beyond pos_tol / rot_tol
    from the initial pose) and blend into the real ground truth over `blend` s."""
    R = Rotation.from_quat(q)
    first = t <= t[0] + 0.5
    p0 = np.median(p[first], axis=0)
    R0 = R[first].mean()
    moved = (np.linalg.norm(p - p0, axis=1) > pos_tol) | ((R0.inv() * R).magnitude() > rot_tol)
    if not moved.any() or t[np.argmax(moved)] < t[0] + 1.0 + blend:
        return p, q
    t_move = t[np.argmax(moved)] - 0.2
    w = np.clip((t - (t_move - blend)) / blend, 0.0, 1.0)
    w = w * w * (3 - 2 * w)                               # smoothstep: C1 blend
    p_out = p0 + w[:, None] * (p - p0)
    rel = (R0.inv() * R).as_rotvec()
    q_out = (R0 * Rotation.from_rotvec(w[:, None] * rel)).as_quat()
    return p_out, q_out


def from_euroc(sequence, start=0.0, duration=None, knot_dt=0.1, hold_still=True):
    """Window [start, start+duration] s after the first ground-truth sample.
    hold_still: make the initial standstill exactly static (see above)."""
    path = euroc_gt_file(sequence)
    t_abs, p, q = load_tum(path)
    t_ref_ns = int(round(t_abs[0] * 1e9))
    t = t_abs - t_abs[0]
    pad = 0.5
    if duration is None:
        duration = t[-1] - start - 2 * pad
    t_begin, t_end = float(start), float(start) + float(duration)
    if t_begin - pad < t[0] or t_end + pad > t[-1]:
        raise ValueError("%s: window [%.2f, %.2f] s must lie inside [%.2f, %.2f] s "
                         "(0.5 s kept at each end for the spline)"
                         % (path, t_begin, t_end, t[0] + pad, t[-1] - pad))
    # start the window on a whole millisecond of the absolute clock, like EuRoC stamps
    shift_ns = (-(t_ref_ns + int(round(t_begin * 1e9)))) % 1_000_000
    t_begin += shift_ns * 1e-9
    t_end += shift_ns * 1e-9
    if hold_still:
        p, q = _hold_leading_standstill(t, p, q)
    rots = Rotation.from_quat(q)
    slerp = Slerp(t, rots)

    def R_at(tt):
        return slerp(np.clip(tt, t[0], t[-1])).as_matrix()

    pos, rot = _fit(t, p, R_at, t_begin, t_end, knot_dt)
    return Trajectory(t_ref_ns, pos, rot, t_begin, t_end, name=path.stem)


def synthetic(seed, duration, speed=1.0, rotation_rate=1.0, center=(0.0, 0.0, 1.3),
              extent=(2.5, 2.5, 0.6), knot_dt=0.05, t_ref_ns=1_500_000_000_000_000_000):
    """Phone-like hand-held motion: sums of sinusoids in position, yaw sweeps and
    pitch/roll wobble of a forward-looking camera. Frequencies are scaled so the
    RMS speed (m/s) and RMS rotation rate (rad/s) match the request; amplitudes
    stay within `extent` (half sizes, m) around `center`."""
    rng = np.random.default_rng(seed)
    pad = 0.5
    t = np.arange(-pad - 0.2, duration + pad + 0.2, 0.005)
    center = np.asarray(center, float)
    extent = np.asarray(extent, float)
    n_comp = 3
    f_pos = rng.uniform(0.05, 0.25, (3, n_comp))
    a_pos = rng.uniform(0.3, 1.0, (3, n_comp))
    a_pos *= (extent / a_pos.sum(axis=1))[:, None]
    ph_pos = rng.uniform(0, 2 * np.pi, (3, n_comp))
    f_rot = rng.uniform(0.1, 0.6, (3, n_comp))
    a_rot = rng.uniform(0.3, 1.0, (3, n_comp)) * np.array([[1.2], [0.35], [0.2]])
    ph_rot = rng.uniform(0, 2 * np.pi, (3, n_comp))

    def sample(sp, sr):
        arg = 2 * np.pi * f_pos[None] * sp * t[:, None, None] + ph_pos[None]
        p = center + (a_pos[None] * np.sin(arg)).sum(axis=2)
        arg = 2 * np.pi * f_rot[None] * sr * t[:, None, None] + ph_rot[None]
        ang = (a_rot[None] * np.sin(arg)).sum(axis=2)     # yaw, pitch, roll
        yaw = ang[:, 0] + rng_yaw0
        cy, sy = np.cos(yaw), np.sin(yaw)
        R_w_c0 = np.zeros((len(t), 3, 3))
        R_w_c0[:, :, 0] = np.column_stack([sy, -cy, 0 * cy])   # camera x: right
        R_w_c0[:, :, 1] = [0.0, 0.0, -1.0]                     # camera y: down
        R_w_c0[:, :, 2] = np.column_stack([cy, sy, 0 * cy])    # camera z: forward
        R_w_c = R_w_c0 @ so3.exp(np.column_stack([ang[:, 1], 0 * yaw, ang[:, 2]]))
        return p, R_w_c

    rng_yaw0 = rng.uniform(0, 2 * np.pi)
    # Scaling the frequencies scales speed and rate, but also changes which part
    # of the signals falls in the window: iterate to match the RMS on the window.
    inside = (t >= 0.0) & (t <= duration)
    sp = sr = 1.0
    for _ in range(6):
        p, R = sample(sp, sr)
        v = np.linalg.norm(np.diff(p, axis=0), axis=1)[inside[1:]] / 0.005
        w = np.linalg.norm(so3.log(np.swapaxes(R[:-1], 1, 2) @ R[1:]), axis=1)[inside[1:]] / 0.005
        sp *= speed / np.sqrt(np.mean(v ** 2))
        sr *= rotation_rate / np.sqrt(np.mean(w ** 2))
    p, R_w_c = sample(sp, sr)
    # the camera is mounted like EuRoC's cam0: R_w_b = R_w_c R_b_c^T
    from .camera import load_euroc_cam0
    R_b_c = load_euroc_cam0().T_b_c[:3, :3]
    R_w_b = R_w_c @ R_b_c.T
    slerp = Slerp(t, Rotation.from_matrix(R_w_b))

    def R_at(tt):
        return slerp(np.clip(tt, t[0], t[-1])).as_matrix()

    pos, rot = _fit(t, p, R_at, 0.0, float(duration), knot_dt)
    return Trajectory(t_ref_ns, pos, rot, 0.0, float(duration), name="synthetic")
