"""Body (IMU) trajectories: EuRoC ground truth fitted by a C^4 spline on
R^3 x SO(3), or synthetic phone-like motion or a scripted hand-held walk
(walks, pans, pauses) fitted the same way.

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


def _hold_standstill_from(t, p, q, t_from, pos_tol=0.02, rot_tol=np.radians(1.0), blend=0.5):
    """Like _hold_leading_standstill for a window that starts at t_from inside
    a standstill anywhere in the flight (e.g. MH_03 and MH_04 stand on the
    ground from 7.5 s and 9.5 s until take-off): the pose is held at its value
    around t_from from the last deviation before t_from (blending in) until
    shortly before the next one (blending out)."""
    R = Rotation.from_quat(q)
    ref = (t >= t_from) & (t <= t_from + 0.5)
    if not ref.any():
        return p, q
    p0 = np.median(p[ref], axis=0)
    R0 = R[ref].mean()
    moved = (np.linalg.norm(p - p0, axis=1) > pos_tol) | ((R0.inv() * R).magnitude() > rot_tol)
    after = moved & (t >= t_from)
    before = moved & (t < t_from)
    if not after.any() or t[np.argmax(after)] < t_from + 1.0:
        return p, q
    t_move = t[np.argmax(after)] - 0.2
    w = np.clip((t - (t_move - blend)) / blend, 0.0, 1.0)
    if before.any():
        t_settled = t[len(t) - 1 - np.argmax(before[::-1])] + 0.2
        if t_settled + blend > t_from:
            return p, q
        w = np.maximum(w, np.clip((t_settled + blend - t) / blend, 0.0, 1.0))
    w = w * w * (3 - 2 * w)                               # smoothstep: C1 blend
    p_out = p0 + w[:, None] * (p - p0)
    rel = (R0.inv() * R).as_rotvec()
    q_out = (R0 * Rotation.from_rotvec(w[:, None] * rel)).as_quat()
    return p_out, q_out


def from_euroc(sequence, start=0.0, duration=None, knot_dt=0.1, hold_still=True,
               hold_still_from_window=False):
    """Window [start, start+duration] s after the first ground-truth sample.
    hold_still: make the initial standstill exactly static (see above);
    hold_still_from_window: hold a standstill the window starts in, wherever
    it is in the flight (used with the recorded IMU)."""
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
    if hold_still and hold_still_from_window:
        p, q = _hold_standstill_from(t, p, q, t_begin)
    elif hold_still:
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


# Motion thresholds of "first motion" (benchmarks report times after it)
FIRST_MOTION_SPEED = 0.05       # m/s
FIRST_MOTION_RATE = 0.05        # rad/s


def first_motion(traj, t_from=None, speed=FIRST_MOTION_SPEED, rate=FIRST_MOTION_RATE):
    """First time (relative s) at or after t_from (default: the window start)
    when the speed exceeds `speed` or the rotation rate `rate`; None if the
    body never moves. Found on a 5 ms grid and refined to 0.1 ms."""
    t0 = traj.t_begin if t_from is None else max(float(t_from), traj.t_begin)

    def moving(t):
        k = traj.kinematics(t)
        return ((np.linalg.norm(k["v_w"], axis=1) > speed)
                | (np.linalg.norm(k["omega_b"], axis=1) > rate))

    coarse = np.append(np.arange(t0, traj.t_end, 0.005), traj.t_end)
    m = moving(coarse)
    if not m.any():
        return None
    i = int(np.argmax(m))
    if i == 0:
        return float(coarse[0])
    fine = np.linspace(coarse[i - 1], coarse[i], 51)
    return float(fine[int(np.argmax(moving(fine)))])


def _smootherstep(u):
    """0 -> 1 on [0, 1] with zero 1st to 4th derivatives at both ends (degree 9),
    so that sums of such ramps keep the trajectory C^4."""
    u = np.clip(u, 0.0, 1.0)
    return u ** 5 * (126 + u * (-420 + u * (540 + u * (-315 + 70 * u))))


def _smootherstep_integral(u):
    """Integral of _smootherstep from 0 to u (u in [0, 1]); 0.5 at u = 1."""
    u = np.clip(u, 0.0, 1.0)
    return u ** 6 * (21 + u * (-60 + u * (67.5 + u * (-35 + 7 * u))))


class _Move:
    """A move by `delta` (any shape) that starts at t_start, ramps its rate up
    over `ramp` s, cruises and ramps down, ending at t_start + duration; the
    rate profile is a plateau with _smootherstep edges."""

    def __init__(self, t_start, duration, ramp, delta):
        self.t_start, self.duration = float(t_start), float(duration)
        self.ramp = min(float(ramp), 0.5 * self.duration)
        self.delta = np.asarray(delta, float)

    @property
    def t_end(self):
        return self.t_start + self.duration

    def rate_profile(self, t):
        """Rate relative to the cruise rate, in [0, 1]."""
        x = np.asarray(t, float) - self.t_start
        up = _smootherstep(x / self.ramp)
        down = _smootherstep((self.duration - x) / self.ramp)
        return np.minimum(up, down)

    def fraction(self, t):
        """Part of delta done at times t (0 before, 1 after)."""
        x = np.asarray(t, float) - self.t_start
        T, r = self.duration, self.ramp
        done = np.where(x < r, r * _smootherstep_integral(x / r),
                        np.where(x < T - r, 0.5 * r + (x - r),
                                 (T - r) - r * _smootherstep_integral((T - x) / r)))
        return np.clip(done / (T - r), 0.0, 1.0)

    @staticmethod
    def for_distance(t_start, distance, cruise_rate, ramp):
        """Move covering `distance` at `cruise_rate` (the ramps cost ramp/2 s each)."""
        ramp = min(ramp, distance / cruise_rate)
        return t_start, distance / cruise_rate + ramp, ramp


def _wrap(angle):
    return (angle + np.pi) % (2 * np.pi) - np.pi


def handheld(seed, duration, center=(0.0, 0.0), walk_area=(1.8, 1.4), height=(1.2, 1.6),
             walk_speed=(0.3, 0.65), turn_rate=(0.12, 0.25), pause=(1.0, 3.0),
             initial_still=(1.0, 2.0), t_first_image=0.25, R_b_c=None, knot_dt=0.05,
             t_ref_ns=1_600_000_000_000_000_000):
    """A person walking through a room with a phone or a RealSense held in front:
    held exactly still for `initial_still` s after the first image, then a
    script of walks between points of the floor area (center +- walk_area, at
    `walk_speed`, sometimes flowing into the next walk without a stop), slow
    pans on the spot (`turn_rate`), pauses standing still (`pause` s), with
    the yaw turning towards where the person walks, slow changes of pitch
    and, while walking, step bob and sway. Every part is a _Move with C^4
    edges; the sum is sampled and fitted by the C^4 spline like the other
    trajectory types. R_b_c: camera mount (camera looks forward, level)."""
    rng = np.random.default_rng(seed)
    pad = 0.5
    dt = 0.005
    t = np.arange(-pad - 0.2, duration + pad + 0.2, dt)
    t_stop = duration + pad + 0.2
    center = np.asarray(center, float)[:2]
    half = np.asarray(walk_area, float)
    h_lo, h_hi = float(height[0]), float(height[1])
    # body height stays 5 cm inside the range (step bob is a few millimetres)
    z_lo, z_hi = h_lo + 0.05, h_hi - 0.05

    p_now = np.append(center + rng.uniform(-0.6, 0.6, 2) * half,
                      rng.uniform(z_lo + 0.3 * (z_hi - z_lo), z_hi - 0.3 * (z_hi - z_lo)))
    yaw_now = rng.uniform(-np.pi, np.pi)
    pitch_now = rng.uniform(-0.15, 0.05)       # a little downwards, as people hold a phone
    p0, yaw0, pitch0 = p_now.copy(), yaw_now, pitch_now
    pos_moves, rot_moves, walks = [], [], []   # rot deltas: (yaw, pitch, roll)

    def inside(xy, shrink=0.9):
        return np.all(np.abs(xy - center) <= shrink * half)

    yaw_free = -np.inf          # end of the last turn
    pitch_free = -np.inf

    def pitch_change(t_start, length):
        """A slow look up or down, if the move leaves time for it."""
        nonlocal pitch_now, pitch_free
        if t_start < pitch_free:
            return
        target = np.clip(pitch_now + rng.uniform(-0.12, 0.12), -0.25, 0.12)
        d = target - pitch_now
        rate = rng.uniform(0.03, 0.08)
        if abs(d) < 0.01 or abs(d) / rate > length:
            return
        ts, T, r = _Move.for_distance(t_start, abs(d), rate, 0.6)
        rot_moves.append(_Move(ts, T, r, [0.0, d, 0.0]))
        pitch_now = target
        pitch_free = ts + T

    def turn(t_start, angle, within=None):
        """Yaw by `angle`, at a rate from turn_rate (faster, up to its maximum,
        to finish `within` s)."""
        nonlocal yaw_now, yaw_free
        rate = rng.uniform(*turn_rate)
        if within is not None:
            rate = float(np.clip(abs(angle) / max(within, 1e-9), rate, turn_rate[1]))
        # one turn at a time: overlapping turns would add their rates
        ts, T, r = _Move.for_distance(max(t_start, yaw_free), abs(angle), rate, 0.8)
        rot_moves.append(_Move(ts, T, r, [angle, 0.0, 0.0]))
        yaw_now += angle
        yaw_free = ts + T
        return ts + T

    t_now = t_first_image + rng.uniform(*initial_still)
    script = [("still", t[0], t_now)]      # (action, start, end), for tests and reports
    pause_due = t_now + rng.uniform(6.0, 12.0)
    last = "still"
    last_walk_end = None
    while t_now < t_stop:
        u = rng.uniform()
        action = "walk" if u < 0.75 else ("pan" if u < 0.88 else "pause")
        if t_now >= pause_due:
            action = "pause"        # people stop every 6-12 s of moving
        if last == "still" and action == "pause":
            action = "walk"
        if action == "pause" and last == "pause":
            action = "pan"
        if action == "walk":
            # the next point: 1-3 m away, mostly where the camera looks (the
            # camera looks along yaw), sometimes a step aside
            cand = center + rng.uniform(-0.9, 0.9, (64, 2)) * half
            d_xy = cand - p_now[:2]
            dist = np.linalg.norm(d_xy, axis=1)
            bearing = np.arctan2(d_xy[:, 1], d_xy[:, 0])
            off = np.abs(_wrap(bearing - yaw_now))
            ok = (dist > 1.0) & (dist < 3.0) & (off < 1.6)
            if not ok.any():
                action = "pan"      # facing a wall: turn towards the room first
            else:
                weight = np.where(ok, np.exp(-(off / 0.7) ** 2), 0.0)
                j = int(rng.choice(len(cand), p=weight / weight.sum()))
                target = np.append(cand[j], np.clip(p_now[2] + rng.uniform(-0.08, 0.08), z_lo, z_hi))
                delta = target - p_now
                speed = rng.uniform(*walk_speed)
                start = t_now
                if last == "walk" and rng.uniform() < 0.6 and last_walk_end is not None:
                    # flow into the next walk without stopping
                    start = max(last_walk_end - rng.uniform(0.3, 0.7), t_now - 1.0)
                ts, T, r = _Move.for_distance(start, np.linalg.norm(delta), speed, 1.0)
                pos_moves.append(_Move(ts, T, r, delta))
                walks.append(pos_moves[-1])
                p_now = target
                look = _wrap(bearing[j] + rng.uniform(-0.4, 0.4) - yaw_now)
                look = float(np.clip(look, -1.0, 1.0))
                t_turn_end = ts
                if abs(look) > 0.05:
                    t_turn_end = turn(ts - rng.uniform(0.0, 0.4), look, within=T)
                pitch_change(ts + 0.5, T - 1.0)
                last_walk_end = ts + T
                script.append(("walk", ts, max(ts + T, t_turn_end)))
                t_now = max(ts + T, t_turn_end)
                last = "walk"
                continue
        if action == "pan":
            to_center = _wrap(np.arctan2(*(center - p_now[:2])[::-1]) - yaw_now)
            within = None
            if not inside(p_now[:2] + 1.0 * np.array([np.cos(yaw_now), np.sin(yaw_now)]), 0.9):
                # facing a wall: turn towards the room at the fastest turn rate,
                # by at most 1.2 rad (a turn-around at a few tenths of rad/s
                # would take 10 s)
                angle = np.sign(to_center) * min(abs(to_center), rng.uniform(0.6, 1.2))
                within = 0.0
            else:
                angle = rng.choice([-1.0, 1.0]) * rng.uniform(0.4, 1.0)
            t_end = turn(t_now, float(angle), within)
            pitch_change(t_now + 0.3, t_end - t_now - 0.6)
            script.append(("pan", t_now, t_end))
            t_now = t_end
            last = "pan"
            continue
        script.append(("pause", t_now, t_now + rng.uniform(*pause)))
        t_now = script[-1][2]
        pause_due = t_now + rng.uniform(6.0, 12.0)
        last = "pause"

    # walking: step bob and sway of the hand, and slow wander of the view,
    # all scaled by the walking speed profile so that they vanish at rest
    envelope = np.zeros_like(t)
    for w in walks:
        envelope += w.rate_profile(t)
    f_step = rng.uniform(1.6, 2.0)
    ph = rng.uniform(0, 2 * np.pi, 6)
    bob = rng.uniform(0.003, 0.006) * np.sin(2 * np.pi * f_step * t + ph[0])
    sway = rng.uniform(0.003, 0.006) * np.sin(np.pi * f_step * t + ph[1])
    wobble_pitch = (rng.uniform(0.002, 0.004) * np.sin(2 * np.pi * f_step * t + ph[2])
                    + rng.uniform(0.01, 0.02) * np.sin(2 * np.pi * rng.uniform(0.15, 0.35) * t + ph[3]))
    wobble_roll = (rng.uniform(0.003, 0.006) * np.sin(np.pi * f_step * t + ph[4])
                   + rng.uniform(0.01, 0.02) * np.sin(2 * np.pi * rng.uniform(0.1, 0.3) * t + ph[5]))

    p = np.tile(p0, (len(t), 1))
    for m in pos_moves:
        p += m.fraction(t)[:, None] * m.delta
    ang = np.tile([yaw0, pitch0, 0.0], (len(t), 1))
    for m in rot_moves:
        ang += m.fraction(t)[:, None] * m.delta
    yaw = ang[:, 0]
    p[:, 2] += envelope * bob
    p[:, 0] += envelope * sway * -np.sin(yaw)
    p[:, 1] += envelope * sway * np.cos(yaw)
    pitch = ang[:, 1] + envelope * wobble_pitch
    roll = envelope * wobble_roll

    # camera: x right, y down, z forward at yaw, then pitch (about camera x,
    # positive looks up) and roll (about the optical axis)
    cy, sy = np.cos(yaw), np.sin(yaw)
    R_w_c0 = np.zeros((len(t), 3, 3))
    R_w_c0[:, :, 0] = np.column_stack([sy, -cy, 0 * cy])
    R_w_c0[:, :, 1] = [0.0, 0.0, -1.0]
    R_w_c0[:, :, 2] = np.column_stack([cy, sy, 0 * cy])
    R_c0_c = so3.exp(np.column_stack([pitch, 0 * yaw, 0 * yaw])) @ so3.exp(
        np.column_stack([0 * yaw, 0 * yaw, roll]))
    R_w_c = R_w_c0 @ R_c0_c
    if R_b_c is None:
        from .camera import load_euroc_cam0
        R_b_c = load_euroc_cam0().T_b_c[:3, :3]
    R_w_b = R_w_c @ np.asarray(R_b_c, float).T
    slerp = Slerp(t, Rotation.from_matrix(R_w_b))

    def R_at(tt):
        return slerp(np.clip(tt, t[0], t[-1])).as_matrix()

    pos, rot = _fit(t, p, R_at, 0.0, float(duration), knot_dt)
    traj = Trajectory(t_ref_ns, pos, rot, 0.0, float(duration), name="handheld")
    traj.script = script
    return traj
