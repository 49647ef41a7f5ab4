"""How readily td_vio starts and how well it tracks on independent simulated
cases: each case (scenario, seed, offset, feature cap) is rendered on its own,
run through td_vio_run, and scored by time to first estimate after the first
motion, coverage, resets, ATE and the final offset error.

    start_bench --scenario config/sim/handheld_room.yaml --seeds 100-129 --td-range 0.08 \
        --out /tmp/start_bench [--max-cnt 150] [--duration 30] [--cache DIR]
"""
import argparse
import concurrent.futures
import json
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import yaml

from td_vio_eval import runner as trun
from td_vio_eval import trajectory_io as tio

HERE = os.path.dirname(os.path.realpath(__file__))
REPO = os.path.realpath(os.path.join(HERE, "..", ".."))
SIMULATE = os.path.join(REPO, "scripts", "td_vio_simulate")


def parse_seeds(text):
    seeds = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            seeds += list(range(int(a), int(b) + 1))
        else:
            seeds.append(int(part))
    return seeds


def case_td(seed, td_range, fixed):
    """The case's offset: fixed, or drawn from the seed in [-td_range, td_range]
    (independent of everything else the seed draws)."""
    if fixed is not None:
        return fixed
    rng = np.random.default_rng([seed, 7919])
    return float(np.round(rng.uniform(-td_range, td_range), 3))


def summary_from_outputs(run_dir, td_csv):
    """For a runner that writes no summary.json (an older build): the same
    numbers from its td_bias.csv and log, with the same rules (estimates
    more than 0.5 s apart leave a hole)."""
    stamps = tio.read_sim_td(td_csv)["stamp_s"]
    est = np.loadtxt(os.path.join(run_dir, "td_bias.csv"), delimiter=",", comments="#", ndmin=2)
    with open(os.path.join(run_dir, "run.log")) as f:
        log = f.read()
    m = re.search(r"(\d+) frames in, (\d+) estimated, (\d+) resets", log)
    ate = re.search(r"ATE \(SE\(3\)-aligned, \d+ poses\): ([0-9.e+-]+|nan) m", log)
    speed = re.search(r"\(([0-9.]+)x real time\)", log)
    s = {"resets": int(m.group(3)) if m else 0, "reset_reasons": [], "time_to_first_estimate_s": None,
         "coverage": 0.0, "final_td_s": None, "ate_m": None,
         "realtime_factor": float(speed.group(1)) if speed else None}
    if ate and ate.group(1) != "nan":
        s["ate_m"] = float(ate.group(1))
    if len(est):
        t = est[:, 0]
        s["time_to_first_estimate_s"] = float(t[0] - stamps[0])
        d = np.diff(t)
        s["coverage"] = float(min(1.0, d[(d > 0) & (d <= 0.5)].sum() / (stamps[-1] - stamps[0])))
        s["final_td_s"] = float(est[-1, 2])
    return s


def first_translation_s(gt_tum, t_first_image, speed=0.05):
    """Seconds from the first image to the first time the true speed exceeds
    `speed` [m/s]: monocular VIO needs translation, a pan in place is not enough."""
    gt = np.loadtxt(gt_tum, comments="#", ndmin=2)
    v = np.linalg.norm(np.diff(gt[:, 1:4], axis=0), axis=1) / np.diff(gt[:, 0])
    moving = np.nonzero(v > speed)[0]
    return None if len(moving) == 0 else float(gt[moving[0], 0] - t_first_image)


def render(scenario, seed, td, max_cnt, duration, dest, log):
    if os.path.exists(os.path.join(dest, "info.yaml")) and os.path.exists(os.path.join(dest, "sim.bag")):
        return dest
    tmp = dest + ".partial"
    shutil.rmtree(tmp, ignore_errors=True)
    cmd = ["/usr/bin/python3", SIMULATE, "--scenario", scenario, "--seed", str(seed), "--out", tmp,
           "--no-asl", "--quiet"]
    if td is not None:
        cmd += ["--td", repr(td)]
    if max_cnt is not None:
        cmd += ["--max-cnt", str(max_cnt)]
    if duration is not None:
        cmd += ["--duration", str(duration)]
    env = dict(os.environ, PATH="/usr/bin:/bin:" + os.environ.get("PATH", ""))
    with open(log, "w") as f:
        rc = subprocess.call(cmd, stdout=f, stderr=subprocess.STDOUT, env=env)
    if rc != 0 or not os.path.exists(os.path.join(tmp, "info.yaml")):
        raise RuntimeError("rendering failed (exit %d): %s" % (rc, log))
    shutil.rmtree(dest, ignore_errors=True)
    os.rename(tmp, dest)
    return dest


def run_case(case, args):
    name = case["name"]
    data = render(case["scenario"], case["seed"], case["td"], args.max_cnt, args.duration,
                  os.path.join(args.cache, name), os.path.join(args.out, name + ".render.log"))
    run_dir = os.path.join(args.out, name)
    shutil.rmtree(run_dir, ignore_errors=True)
    os.makedirs(run_dir)
    cmd = [args.runner, "--config", os.path.join(data, "vins_config.yaml"), "--bag", os.path.join(data, "sim.bag"),
           "--out", run_dir, "--gt", os.path.join(data, "groundtruth.tum")] + args.runner_args
    with open(os.path.join(run_dir, "run.log"), "w") as f:
        rc = subprocess.call(cmd, stdout=f, stderr=subprocess.STDOUT, cwd=REPO)
    row = dict(case)
    row["exit"] = rc
    if rc != 0:
        row["error"] = "td_vio_run exit %d (%s)" % (rc, os.path.join(run_dir, "run.log"))
        return row
    s = trun.read_summary(run_dir)
    if s is None:
        s = summary_from_outputs(run_dir, os.path.join(data, "td.csv"))
    with open(os.path.join(data, "info.yaml")) as f:
        info = yaml.safe_load(f)
    sc_path = os.path.join(data, "scenario.yaml")
    with open(sc_path) as f:
        sc = yaml.safe_load(f)
    truth = tio.read_sim_td(os.path.join(data, "td.csv"))  # td_s: the middle row's offset
    first_motion = info.get("first_motion_s")
    row.update(first_motion_s=first_motion, first_estimate_s=s["time_to_first_estimate_s"],
               coverage=s["coverage"], resets=s["resets"], reset_reasons=s["reset_reasons"],
               ate_m=s.get("ate_m"), realtime_factor=s.get("realtime_factor"),
               waiting_reason=s.get("waiting_reason"))
    first_translation = first_translation_s(os.path.join(data, "groundtruth.tum"), truth["stamp_s"][0])
    row["first_translation_s"] = first_translation
    row["delay_after_translation_s"] = (None if s["time_to_first_estimate_s"] is None or first_translation is None
                                        else s["time_to_first_estimate_s"] - first_translation)
    if s["time_to_first_estimate_s"] is not None and first_motion is not None:
        row["delay_after_motion_s"] = s["time_to_first_estimate_s"] - float(first_motion)
    else:
        row["delay_after_motion_s"] = None
    if s.get("final_td_s") is not None:
        row["td_error_ms"] = 1e3 * (s["final_td_s"] - truth["td_s"][-1])
    row["max_cnt"] = (sc.get("vins") or {}).get("max_cnt", args.max_cnt)
    if row["td"] is None:
        row["td"] = float(truth["td_clock_s"][0])
    return row


def fmt(v, spec):
    return "-" if v is None else format(v, spec)


def table(rows, limit_s):
    lines = ["| case | td [ms] | first motion [s] | first translation [s] | first estimate [s] | after motion [s] | after translation [s] | coverage | resets | ATE [m] | final td err [ms] | x real time |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            lines.append("| %s | %s | %s |" % (r["name"], fmt(None if r["td"] is None else 1e3 * r["td"], "+.0f"), r["error"]))
            continue
        lines.append("| %s | %+.0f | %s | %s | %s | %s | %s | %s | %d | %s | %s | %s |" % (
            r["name"], 1e3 * r["td"], fmt(r["first_motion_s"], ".2f"), fmt(r["first_translation_s"], ".2f"),
            fmt(r["first_estimate_s"], ".2f"), fmt(r["delay_after_motion_s"], ".2f"),
            fmt(r["delay_after_translation_s"], ".2f"), fmt(r["coverage"], ".3f"), r["resets"], fmt(r["ate_m"], ".3f"),
            fmt(r.get("td_error_ms"), "+.1f"), fmt(r["realtime_factor"], ".2f")))
    ok = [r for r in rows if "error" not in r]
    delays = [r["delay_after_motion_s"] for r in ok]
    started = [d for d in delays if d is not None]
    within = sum(1 for d in started if d <= limit_s)
    cov = [r["coverage"] for r in ok]
    ate = [r["ate_m"] for r in ok if r["ate_m"] is not None]
    tde = [abs(r["td_error_ms"]) for r in ok if r.get("td_error_ms") is not None]
    resets = sum(r["resets"] for r in ok)
    after_tr = [r["delay_after_translation_s"] for r in ok if r.get("delay_after_translation_s") is not None]
    within_tr = sum(1 for d in after_tr if d <= limit_s)
    summary = [
        "",
        "cases: %d; started: %d; first estimate within %.1f s of the first motion: %d (%.0f %%), "
        "of the first translation: %d (%.0f %%)" % (
            len(rows), len(started), limit_s, within, 100.0 * within / max(1, len(rows)),
            within_tr, 100.0 * within_tr / max(1, len(rows))),
        "delay after motion [s]: mean %s, worst %s" % (fmt(np.mean(started) if started else None, ".2f"),
                                                     fmt(max(started) if started else None, ".2f")),
        "coverage: mean %s, worst %s; resets: %d in %d cases" % (
            fmt(np.mean(cov) if cov else None, ".3f"), fmt(min(cov) if cov else None, ".3f"), resets,
            sum(1 for r in ok if r["resets"] > 0)),
        "ATE [m]: mean %s, worst %s; |final td error| [ms]: mean %s, worst %s" % (
            fmt(np.mean(ate) if ate else None, ".3f"), fmt(max(ate) if ate else None, ".3f"),
            fmt(np.mean(tde) if tde else None, ".1f"), fmt(max(tde) if tde else None, ".1f")),
    ]
    return "\n".join(lines + summary) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(prog="start_bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", required=True, action="append", help="scenario YAML (repeatable)")
    ap.add_argument("--seeds", default="100-109", help="e.g. 100-129 or 1,2,5")
    ap.add_argument("--td", type=float, default=None, help="one offset for every case [s]")
    ap.add_argument("--td-range", type=float, default=0.08, help="else drawn per seed in [-r, r] [s]")
    ap.add_argument("--scenario-td", action="store_true", help="keep each scenario's own offset")
    ap.add_argument("--max-cnt", type=int, default=None, help="tracker feature cap (VINS-Mono max_cnt)")
    ap.add_argument("--duration", type=float, default=None, help="image span override [s]")
    ap.add_argument("--limit", type=float, default=2.0, help="first-estimate goal after the first motion [s]")
    ap.add_argument("--out", required=True)
    ap.add_argument("--cache", default=None, help="rendered cases (default: <out>/data)")
    ap.add_argument("--runner", default=trun.find_runner(), help=f"td_vio_run (default %(default)s; ${trun.ENV} sets it)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("runner_args", nargs="*", help="after --: passed to td_vio_run")
    args = ap.parse_args(argv)
    args.cache = args.cache or os.path.join(args.out, "data")
    if not trun.is_runner(args.runner):
        sys.exit("start_bench: " + trun.missing_runner_message(args.runner))
    os.makedirs(args.out, exist_ok=True)
    os.makedirs(args.cache, exist_ok=True)
    cases = []
    for scenario in args.scenario:
        stem = os.path.splitext(os.path.basename(scenario))[0]
        for seed in parse_seeds(args.seeds):
            td = None if args.scenario_td else case_td(seed, args.td_range, args.td)
            tag = "%s_s%d" % (stem, seed) if td is None else "%s_s%d_td%+04d" % (stem, seed, int(round(1e3 * td)))
            if args.max_cnt is not None:
                tag += "_f%d" % args.max_cnt
            if args.duration is not None:
                tag += "_d%g" % args.duration
            cases.append(dict(name=tag, scenario=os.path.abspath(scenario), seed=seed, td=td))
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        rows = list(pool.map(lambda c: run_case(c, args), cases))
    text = table(rows, args.limit)
    with open(os.path.join(args.out, "start_bench.md"), "w") as f:
        f.write("# %s\n\n" % " ".join(["start_bench"] + (argv if argv is not None else sys.argv[1:])))
        f.write(text)
    with open(os.path.join(args.out, "start_bench.json"), "w") as f:
        json.dump(rows, f, indent=1)
    print(text, end="")
    return 0
