"""ATE, RPE and time-offset metrics of a td_vio (or other) trajectory against ground truth, on evo."""
import copy

import numpy as np
from evo.core import filters as evo_filters
from evo.core import metrics as evo_metrics
from evo.core.trajectory import PoseTrajectory3D


class EvaluationError(Exception):
    """Inputs that read fine but cannot be compared (no overlap in time, too few poses)."""


def _slerp(q0, q1, s):
    """Row-wise slerp of unit quaternions (w, x, y, z)."""
    d = np.sum(q0 * q1, axis=1)
    q1 = np.where(d[:, None] < 0, -q1, q1)
    d = np.abs(d)
    out = np.empty_like(q0)
    lin = d > 0.9995
    out[lin] = q0[lin] + s[lin, None] * (q1[lin] - q0[lin])
    th = np.arccos(np.clip(d[~lin], -1.0, 1.0))
    sn = np.sin(th)
    a = np.sin((1 - s[~lin]) * th) / sn
    b = np.sin(s[~lin] * th) / sn
    out[~lin] = a[:, None] * q0[~lin] + b[:, None] * q1[~lin]
    return out / np.linalg.norm(out, axis=1)[:, None]


def interpolate(t_ref, values_list, t_query, max_gap, quat_index=None):
    """Linear interpolation (slerp for the entry quat_index) of samples at t_ref to t_query.
    Returns (mask, [values]); queries outside t_ref or in a gap longer than max_gap are masked out,
    so a stretch without ground truth is not bridged by a straight line."""
    t_ref = np.asarray(t_ref)
    hi = np.searchsorted(t_ref, t_query, side="left")
    exact = (hi < len(t_ref)) & (t_ref[np.minimum(hi, len(t_ref) - 1)] == t_query)
    inside = (hi > 0) & (hi < len(t_ref))
    lo = np.clip(hi - 1, 0, len(t_ref) - 1)
    hi_c = np.clip(hi, 0, len(t_ref) - 1)
    gap = t_ref[hi_c] - t_ref[lo]
    mask = exact | (inside & (gap <= max_gap))
    lo, hi_c = lo[mask], hi_c[mask]
    tq = t_query[mask]
    s = np.where(hi_c > lo, (tq - t_ref[lo]) / np.where(hi_c > lo, t_ref[hi_c] - t_ref[lo], 1.0), 0.0)
    ex = exact[mask]
    lo = np.where(ex, hi_c, lo)
    s = np.where(ex, 0.0, s)
    out = []
    for k, v in enumerate(values_list):
        v = np.asarray(v)
        if k == quat_index:
            out.append(_slerp(v[lo], v[hi_c], s))
        else:
            out.append(v[lo] + s[:, None] * (v[hi_c] - v[lo]))
    return mask, out


def associate(est, gt, max_gap=0.2):
    """Ground truth interpolated at the estimate's stamps. Returns (est_evo, gt_evo) with the same
    stamps; estimate poses outside the ground truth's coverage are dropped."""
    mask, (p, q) = interpolate(gt.t, [gt.p, gt.q_wxyz], est.t, max_gap, quat_index=1)
    n = int(mask.sum())
    if n < 3:
        raise EvaluationError(
            f"only {n} of {len(est)} poses of {est.path} fall inside the ground truth {gt.path} "
            f"(estimate {est.t[0]:.3f}-{est.t[-1]:.3f} s, ground truth {gt.t[0]:.3f}-{gt.t[-1]:.3f} s): "
            "different clocks or the wrong file?")
    e = PoseTrajectory3D(positions_xyz=est.p[mask].copy(), orientations_quat_wxyz=est.q_wxyz[mask].copy(),
                         timestamps=est.t[mask].copy())
    g = PoseTrajectory3D(positions_xyz=p, orientations_quat_wxyz=q, timestamps=est.t[mask].copy())
    return e, g


def _stats(x):
    x = np.asarray(x, dtype=float)
    return {"rmse": float(np.sqrt(np.mean(x ** 2))), "mean": float(np.mean(x)), "median": float(np.median(x)),
            "max": float(np.max(x)), "n": int(len(x))}


def ate(est_evo, gt_evo, sim3=False):
    """Absolute trajectory error of the translation after SE(3) (or Sim(3)) Umeyama alignment.
    Returns stats, the scale, per-pose translation errors [m] and rotation errors [deg], and the
    aligned estimate."""
    e = copy.deepcopy(est_evo)
    r, t, s = e.align(gt_evo, correct_scale=sim3)
    ape = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
    ape.process_data((gt_evo, e))
    rot = evo_metrics.APE(evo_metrics.PoseRelation.rotation_angle_deg)
    rot.process_data((gt_evo, e))
    out = _stats(ape.error)
    out["scale"] = float(s)
    out["rot_rmse_deg"] = float(np.sqrt(np.mean(np.asarray(rot.error) ** 2)))
    return out, np.asarray(ape.error), np.asarray(rot.error), e


def path_length(traj):
    d = np.linalg.norm(np.diff(traj.positions_xyz, axis=0), axis=1)
    return float(np.sum(d))


def rpe(est_evo, gt_evo, segment_m):
    """Relative pose error over segments of `segment_m` metres of ground-truth path (all pairs,
    10 % length tolerance, as KITTI's relative errors the paper uses). None without such pairs.
    trans_* in metres, rot_* in degrees, drift_pct = mean translation error / segment length."""
    res = {}
    for rel, key in ((evo_metrics.PoseRelation.translation_part, "trans"),
                     (evo_metrics.PoseRelation.rotation_angle_deg, "rot")):
        m = evo_metrics.RPE(rel, delta=segment_m, delta_unit=evo_metrics.Unit.meters, rel_delta_tol=0.1,
                            all_pairs=True, pairs_from_reference=True)
        try:
            m.process_data((gt_evo, est_evo))
        except (evo_metrics.MetricsException, evo_filters.FilterException):
            return None
        err = np.asarray(m.error)
        if len(err) == 0:
            return None
        res[f"{key}_mean"] = float(np.mean(err))
        res[f"{key}_rmse"] = float(np.sqrt(np.mean(err ** 2)))
        res["pairs"] = int(len(err))
    res["drift_pct"] = 100.0 * res["trans_mean"] / segment_m
    return res


def td_errors(td_bias, truth, settle_s=5.0, match_tol=1e-3):
    """Per-frame td estimate vs truth. `truth` is the simulator's td.csv dict (stamp_s, td_s) or a
    constant in seconds. Frames are matched by their recorded stamp. Statistics in ms over the
    frames from `settle_s` after the first estimated one, and (all_*) over every frame."""
    t = td_bias["stamp_s"]
    est = td_bias["td_s"]
    if isinstance(truth, dict):
        idx = np.clip(np.searchsorted(truth["stamp_s"], t), 1, len(truth["stamp_s"]) - 1)
        left = truth["stamp_s"][idx - 1]
        right = truth["stamp_s"][idx]
        pick = np.where(np.abs(t - left) <= np.abs(right - t), idx - 1, idx)
        ok = np.abs(truth["stamp_s"][pick] - t) <= match_tol
        if not np.any(ok):
            raise EvaluationError("no td estimate's stamp matches a frame of the true td (wrong td.csv?)")
        t, est, true = t[ok], est[ok], truth["td_s"][pick[ok]]
    else:
        true = np.full_like(est, float(truth))
    err = est - true
    late = t >= t[0] + settle_s
    sel = err[late] if np.any(late) else err
    return {
        "t": t, "est": est, "true": true,
        "rmse_ms": float(1e3 * np.sqrt(np.mean(sel ** 2))),
        "max_abs_ms": float(1e3 * np.max(np.abs(sel))),
        # over every estimated frame, the start included
        "all_rmse_ms": float(1e3 * np.sqrt(np.mean(err ** 2))),
        "all_max_abs_ms": float(1e3 * np.max(np.abs(err))),
        "final_ms": float(1e3 * est[-1]),
        "mean_ms": float(1e3 * np.mean(est[late] if np.any(late) else est)),
        "final_err_ms": float(1e3 * err[-1]),
        "settle_s": settle_s,
    }


def timing_stats(timing):
    """Estimator time per estimated frame (solve + marginalisation) in ms."""
    per = timing["solve_ms"] + timing["marginalization_ms"]
    return {"frame_p50_ms": float(np.percentile(per, 50)), "frame_p95_ms": float(np.percentile(per, 95)),
            "solve_p50_ms": float(np.percentile(timing["solve_ms"], 50)),
            "solve_p95_ms": float(np.percentile(timing["solve_ms"], 95)), "frames": int(len(per))}
