"""`evaluate`: ATE, RPE, td and bias evaluation of one trajectory, with PNG plots."""
import argparse
import json
import os
import sys

import numpy as np

from . import trajectory_io as tio
from . import metrics as tm

DEFAULT_SEGMENTS = (1.0, 2.0, 5.0, 10.0)
RUN_FILES = ("vins_result_no_loop.csv", "trajectory.tum")


def parse_offset(text):
    """'0.06' (s) or '60ms' -> seconds; ValueError otherwise."""
    t = str(text).strip()
    v = float(t[:-2]) * 1e-3 if t.lower().endswith("ms") else float(t)
    if not np.isfinite(v):
        raise ValueError(text)
    return v


def parse_td_truth(arg):
    """'<td.csv>' (simulator), '<seconds>' or '<N>ms' -> dict or float seconds; None passes."""
    if arg is None:
        return None
    try:
        return parse_offset(arg)
    except ValueError:
        pass
    return tio.read_sim_td(str(arg).strip())


def resolve_estimate(path):
    """A file, or a td_vio_run output folder (its vins_result_no_loop.csv and td_bias/timing)."""
    if os.path.isdir(path):
        for name in RUN_FILES:
            f = os.path.join(path, name)
            if os.path.exists(f):
                side = {k: os.path.join(path, k + ".csv") for k in ("td_bias", "timing")}
                return f, {k: v for k, v in side.items() if os.path.exists(v)}
        raise tio.InputError(f"{path}: folder has none of {', '.join(RUN_FILES)}")
    return path, {}


def evaluate_run(est_path, gt_path, td_bias_path=None, timing_path=None, td_truth=None, out_dir=None,
                 segments=DEFAULT_SEGMENTS, settle_s=5.0, plane="auto", title=None, max_gap=0.2, plots=True,
                 restamp_s=0.0):
    """Evaluates one trajectory. Returns a JSON-able dict of metrics; writes metrics.json and
    top_view/error/td/biases PNGs into out_dir when given. restamp_s is added to every estimate
    stamp: a trajectory written with the recorded image stamp (VINS-Mono) while its state lives at
    stamp + td is compared at the time it describes when given its own td."""
    est = tio.read_trajectory(est_path)
    if restamp_s:
        est.t = est.t + restamp_s
    gt = tio.read_trajectory(gt_path)
    td_bias = tio.read_td_bias(td_bias_path) if td_bias_path else None
    timing = tio.read_timing(timing_path) if timing_path else None
    if isinstance(td_truth, str):
        td_truth = parse_td_truth(td_truth)
    e, g = tm.associate(est, gt, max_gap=max_gap)
    res = {"estimate": est_path, "ground_truth": gt_path, "restamp_s": restamp_s, "poses": len(est),
           "matched": len(e.timestamps),
           "duration_s": float(e.timestamps[-1] - e.timestamps[0]), "gt_path_length_m": tm.path_length(g)}
    se3, terr, rerr, aligned = tm.ate(e, g, sim3=False)
    sim3, _, _, _ = tm.ate(e, g, sim3=True)
    res["ate_se3"] = se3
    res["ate_sim3"] = sim3
    res["scale"] = sim3["scale"]
    res["rpe"] = {}
    for seg in segments:
        r = tm.rpe(e, g, seg)
        if r is not None:
            res["rpe"][f"{seg:g}"] = r
    if res["rpe"]:
        res["drift_pct"] = float(np.mean([r["drift_pct"] for r in res["rpe"].values()]))
        res["rpe_rot_deg_per_m"] = float(np.mean([r["rot_mean"] / float(k) for k, r in res["rpe"].items()]))
    td = None
    if td_bias is not None and td_truth is not None:
        td = tm.td_errors(td_bias, td_truth, settle_s=settle_s)
        res["td"] = {k: v for k, v in td.items() if not isinstance(v, np.ndarray)}
    elif td_bias is not None:
        res["td"] = {"final_ms": float(1e3 * td_bias["td_s"][-1])}
    if timing is not None:
        res["timing"] = tm.timing_stats(timing)
    if out_dir:
        os.makedirs(out_dir, exist_ok=True)
        if plots:
            from . import plots as tp
            name = title or os.path.basename(os.path.dirname(os.path.abspath(est_path)))
            res["plots"] = [tp.top_view(os.path.join(out_dir, "top_view.png"), g, aligned,
                                        f"{name}: top view, ATE {se3['rmse']:.3f} m", plane=plane),
                            tp.error_over_time(os.path.join(out_dir, "error.png"), e.timestamps, terr, rerr,
                                               f"{name}: error over time")]
            if td is not None:
                res["plots"].append(tp.td_over_time(os.path.join(out_dir, "td.png"), td, f"{name}: td_k"))
            if td_bias is not None:
                res["plots"].append(tp.biases_over_time(os.path.join(out_dir, "biases.png"), td_bias,
                                                        f"{name}: IMU biases", gt=gt if gt.bg is not None else None))
        with open(os.path.join(out_dir, "metrics.json"), "w") as f:
            json.dump(res, f, indent=1)
    return res


def summary(res):
    a, s = res["ate_se3"], res["ate_sim3"]
    lines = [f"evaluate: {res['estimate']} ({res['poses']} poses, {res['matched']} matched, "
             f"{res['duration_s']:.1f} s, {res['gt_path_length_m']:.1f} m of ground truth"
             + (f"; stamps re-stamped by {1e3 * res['restamp_s']:+.1f} ms" if res.get("restamp_s") else "") + ")",
             f"  ATE SE(3): rmse {a['rmse']:.4f} m (mean {a['mean']:.4f}, median {a['median']:.4f}, max {a['max']:.4f}),"
             f" rotation rmse {a['rot_rmse_deg']:.2f} deg",
             f"  ATE Sim(3): rmse {s['rmse']:.4f} m, scale {s['scale']:.4f}"]
    for k, r in res["rpe"].items():
        lines.append(f"  RPE {k} m: translation {r['trans_mean']:.4f} m ({r['drift_pct']:.2f} %), "
                     f"rotation {r['rot_mean']:.3f} deg, {r['pairs']} pairs")
    if not res["rpe"]:
        lines.append("  RPE: trajectory shorter than every segment length")
    td = res.get("td")
    if td and "rmse_ms" in td:
        lines.append(f"  td: RMS error {td['rmse_ms']:.2f} ms (max {td['max_abs_ms']:.2f}) after "
                     f"{td['settle_s']:g} s, {td['all_rmse_ms']:.2f} ms (max {td['all_max_abs_ms']:.2f}) over all "
                     f"frames, final {td['final_ms']:.2f} ms")
    elif td:
        lines.append(f"  td: final {td['final_ms']:.2f} ms (no true td given)")
    if "timing" in res:
        t = res["timing"]
        lines.append(f"  estimator per frame: p50 {t['frame_p50_ms']:.1f} ms, p95 {t['frame_p95_ms']:.1f} ms")
    run = res.get("run")
    if run:
        first = run["time_to_first_estimate_s"]
        lines.append("  run: first estimate %s after the first image, coverage %.3f, %d resets%s" % (
            "never" if first is None else f"{first:.2f} s", run["coverage"] or 0.0, run["resets"],
            "".join(f" [{r['count']}x {r['reason']}]" for r in run["reset_reasons"] or [])))
    for p in res.get("plots", []):
        lines.append(f"  plot: {p}")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="evaluate", description=(
        "Evaluate a trajectory (VINS-Mono vins_result_no_loop.csv, EuRoC csv or TUM; or a td_vio_run "
        "output folder) against EuRoC ASL csv or TUM ground truth: ATE (SE(3), Sim(3)), RPE, td, plots."))
    ap.add_argument("estimate", help="trajectory file, or a td_vio_run --out folder")
    ap.add_argument("--gt", required=True, help="ground truth: EuRoC state_groundtruth_estimate0/data.csv or TUM")
    ap.add_argument("--td-bias", help="td_bias.csv of td_vio_run (default: the folder's, if any)")
    ap.add_argument("--timing", help="timing.csv of td_vio_run (default: the folder's, if any)")
    ap.add_argument("--td-true", help="true td: the simulator's td.csv, or a constant in s (0.06) or ms (60ms)")
    ap.add_argument("--out", help="folder for metrics.json and the PNG plots")
    ap.add_argument("--segments", default=",".join(f"{s:g}" for s in DEFAULT_SEGMENTS),
                    help="RPE segment lengths in m, comma separated (default %(default)s)")
    ap.add_argument("--settle", type=float, default=5.0, help="td error counted from this many s after the first estimate")
    ap.add_argument("--plane", default="auto", choices=["auto", "xy", "xz", "yz"],
                    help="plane of the top view (auto: the ground truth's two widest axes)")
    ap.add_argument("--max-gap", type=float, default=0.2, help="longest ground-truth gap interpolated over, s")
    ap.add_argument("--title", help="name in the plot titles")
    ap.add_argument("--restamp", help="add this offset (s, or ms with 'ms') to every estimate stamp: a trajectory "
                                      "stamped with the recorded image time (VINS-Mono), re-stamped by its own td")
    ap.add_argument("--json", action="store_true", help="print the metrics as JSON")
    args = ap.parse_args(argv)
    try:
        segments = [float(x) for x in args.segments.split(",") if x.strip()]
        if not segments or min(segments) <= 0:
            raise ValueError
    except ValueError:
        ap.error(f"--segments: expected positive lengths in m, got {args.segments!r}")
    try:
        restamp = parse_offset(args.restamp) if args.restamp else 0.0
    except ValueError:
        ap.error(f"--restamp: expected an offset in s (0.06) or ms (60ms), got {args.restamp!r}")
    try:
        est, side = resolve_estimate(args.estimate)
        res = evaluate_run(est, args.gt, td_bias_path=args.td_bias or side.get("td_bias"),
                           timing_path=args.timing or side.get("timing"), td_truth=parse_td_truth(args.td_true),
                           out_dir=args.out, segments=segments, settle_s=args.settle, plane=args.plane,
                           title=args.title, max_gap=args.max_gap, restamp_s=restamp)
    except (tio.InputError, tm.EvaluationError) as e:
        print(f"evaluate: error: {e}", file=sys.stderr)
        return 2
    # A td_vio_run folder's summary.json: when the estimate began and how much it covers.
    run_summary = os.path.join(args.estimate, "summary.json") if os.path.isdir(args.estimate) else None
    if run_summary and os.path.exists(run_summary):
        with open(run_summary) as f:
            js = json.load(f)
        res["run"] = {k: js.get(k) for k in ("time_to_first_estimate_s", "coverage", "resets", "reset_reasons")}
    print(json.dumps(res, indent=1) if args.json else summary(res))
    return 0
