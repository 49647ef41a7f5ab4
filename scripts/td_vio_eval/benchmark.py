"""`benchmark`: td_vio's sweep over simulated and real time offsets, per-frame / single / no td.

For every case (a simulator scenario, rendered once, or a real EuRoC calibration bag) and td mode
it runs td_vio_run under /usr/bin/time -v, evaluates the output like `evaluate` does and collects
one table (markdown, csv, json) plus per-run plots and sweep-level summary plots."""
import argparse
import concurrent.futures as cf
import csv
import json
import os
import re
import shutil
import subprocess
import sys
import time
import zlib

import numpy as np

from . import evaluate as tev
from . import trajectory_io as tio
from . import metrics as tm
from . import runner as trun

REPO = os.path.realpath(os.path.join(os.path.dirname(__file__), "..", ".."))
SIMULATE = os.path.join(REPO, "scripts", "td_vio_simulate")
REAL_CONFIG = os.path.join(REPO, "config", "euroc", "euroc_config_td.yaml")
MODES = ("per-frame", "single", "off")
MODE_LABEL = {"per-frame": "per-frame td", "single": "single td (Ours-fix)", "off": "td off"}

# (case, what it varies, true td as written in the table)
FULL_SIM = [
    ("v1_01_gs_td0", "V1_01, global shutter", "0"),
    ("v1_01_gs_tdp030", "V1_01, global shutter", "+30"),
    ("v1_01_gs_tdp060", "V1_01, global shutter", "+60"),
    ("v1_01_gs_tdp090", "V1_01, global shutter", "+90"),
    ("v1_01_gs_tdp120", "V1_01, global shutter", "+120"),
    ("v1_01_gs_tdm060", "V1_01, global shutter", "-60"),
    ("v1_01_gs_td_sin40", "V1_01, global shutter, varying", "40+-25 sin"),
    ("v1_03_gs_td60", "V1_03, global shutter", "+60"),
    ("v1_03_rs30_td60", "V1_03, rolling shutter 30 ms", "+60 (+15 readout)"),
]
SHORT_SIM = [
    ("ci_v1_01_gs_tdp060", "V1_01 20 s, global shutter", "+60"),
    ("ci_v1_01_gs_td_sin40", "V1_01 20 s, global shutter, varying", "40+-25 sin"),
    ("ci_v1_03_rs30_td60", "V1_03 20 s, rolling shutter 30 ms", "+60 (+15 readout)"),
]
REAL = [("april_c0", "real EuRoC calibration run", "0", 0.0),
        ("april_c+60", "real EuRoC calibration run", "+60", 0.060)]
SHORT_REAL = ["april_c+60"]
SHORT_MODES = ("per-frame", "single")


def shared_data_dir():
    env = os.environ.get("TD_VIO_SHARED_DATA")
    return os.path.realpath(env if env else os.path.join(REPO, "..", "shared", "data"))


def render_seed(name, seed):
    """The simulator seed of case `name` in sweep seed `seed`: every case gets its own noise draw
    (the offset cases are independent experiments, not one render with shifted stamps), and every
    sweep seed another one."""
    return 1000 * seed + zlib.crc32(name.encode()) % 1000


class Case:
    def __init__(self, name, what, td_label, kind, td_truth=None, seed=0):
        self.name, self.what, self.td_label, self.kind = name, what, td_label, kind
        self.td_const = td_truth
        self.seed = seed  # the sweep seed; the simulator's is render_seed(name, seed)
        self.data_dir = None  # simulator output folder once rendered / found

    @property
    def render_seed(self):
        return render_seed(self.name, self.seed) if self.kind == "sim" else None

    def with_seed(self, seed):
        return Case(self.name, self.what, self.td_label, self.kind, self.td_const, seed)

    @property
    def bag(self):
        if self.kind == "real":
            return os.path.join(shared_data_dir(), "euroc_imu_april", self.name + ".bag")
        return os.path.join(self.data_dir, "sim.bag")

    @property
    def config(self):
        return REAL_CONFIG if self.kind == "real" else os.path.join(self.data_dir, "vins_config.yaml")

    @property
    def gt(self):
        if self.kind == "real":
            return os.path.join(shared_data_dir(), "euroc_imu_april", "gt.tum")
        return os.path.join(self.data_dir, "mav0", "state_groundtruth_estimate0", "data.csv")

    @property
    def td_truth(self):
        return self.td_const if self.kind == "real" else os.path.join(self.data_dir, "td.csv")


def build_cases(short, only=None):
    sims = SHORT_SIM if short else FULL_SIM
    reals = [r for r in REAL if (r[0] in SHORT_REAL or not short)]
    cases = [Case(n, w, l, "sim") for n, w, l in sims] + [Case(n, w, l, "real", td) for n, w, l, td in reals]
    if only:
        known = {c.name: c for c in cases}
        extra = {n: Case(n, w, l, "sim") for n, w, l in FULL_SIM + SHORT_SIM}
        extra.update({n: Case(n, w, l, "real", td) for n, w, l, td in REAL})
        out = []
        for n in only:
            if n in known:
                out.append(known[n])
            elif n in extra:
                out.append(extra[n])
            elif os.path.exists(os.path.join(REPO, "config", "sim", n + ".yaml")):
                out.append(Case(n, "simulator scenario", "see td.csv", "sim"))
            else:
                raise SystemExit(f"benchmark: unknown case {n!r} (a config/sim/<name>.yaml scenario, april_c0 or april_c+60)")
        cases = out
    return cases


def parse_seeds(text):
    """'0,1,2' or '0-2' (or a mix) -> [0, 1, 2]; ValueError otherwise."""
    seeds = []
    for part in text.split(","):
        a, _, b = part.strip().partition("-")
        seeds += list(range(int(a), int(b) + 1)) if b else [int(a)]
    if not seeds or len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise ValueError(text)
    return seeds


# Mean and worst over the seeds of one case and mode: (title, key, format, worst is the max).
AGGREGATE = [("first estimate [s]", "first_estimate_s", ".2f", True), ("coverage", "coverage", ".3f", False),
             ("ATE SE(3) [m]", "ate_se3_m", ".3f", True), ("ATE Sim(3) [m]", "ate_sim3_m", ".3f", True),
             ("RPE 1 m [m]", "rpe1m_trans_m", ".3f", True), ("RPE 1 m [deg]", "rpe1m_rot_deg", ".2f", True),
             ("td err [ms]", "td_rmse_ms", ".2f", True), ("td max [ms]", "td_max_ms", ".1f", True),
             ("td err all [ms]", "td_all_rmse_ms", ".2f", True), ("td max all [ms]", "td_all_max_ms", ".1f", True)]


def aggregate_table(rows):
    """Per case and mode over its seeds: mean / worst of each AGGREGATE column, resets summed;
    a seed that failed counts as a failure, not as a missing value."""
    groups = {}
    for r in rows:
        groups.setdefault((r["case"], r["mode"]), []).append(r)
    head = "| case | true td [ms] | mode | seeds | ok | " + " | ".join(f"{t} mean / worst" for t, _, _, _ in AGGREGATE) + \
        " | resets |"
    sep = "|---|---|---|---:|---:|" + "---:|" * len(AGGREGATE) + "---:|"
    lines = [head, sep]
    for (case, mode), rs in groups.items():
        ok = [r for r in rs if r["status"] == "ok"]
        cells = [case, str(rs[0]["td_true_ms"]), mode, str(len(rs)), str(len(ok))]
        for _, k, f, worst_is_max in AGGREGATE:
            v = [r[k] for r in ok if r.get(k) is not None and np.isfinite(r[k])]
            if not v:
                cells.append("-")
                continue
            worst = max(v) if worst_is_max else min(v)
            cells.append(f"{format(float(np.mean(v)), f)} / {format(worst, f)}")
        cells.append(str(sum(int(r.get("resets") or 0) for r in rs)))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def sim_ready(d, seed=None):
    """A finished render in d (of simulator seed `seed`, when given: info.yaml says which)."""
    need = ["sim.bag", "td.csv", "vins_config.yaml", os.path.join("mav0", "state_groundtruth_estimate0", "data.csv")]
    if not all(os.path.exists(os.path.join(d, f)) for f in need):
        return False
    if seed is None:
        return True
    try:
        with open(os.path.join(d, "info.yaml")) as f:
            m = re.search(r"^seed: (-?\d+)$", f.read(), re.M)
    except OSError:
        return False
    return bool(m) and int(m.group(1)) == seed


def data_name(case):
    return f"{case.name}_seed{case.render_seed}"


def render(case, data_root, log):
    """Renders the scenario with its own seed into data_root/<name>_seed<render seed> (via a
    temporary folder, so a cut-off render is never taken for a finished one)."""
    final = os.path.join(data_root, data_name(case))
    tmp = final + ".partial"
    shutil.rmtree(tmp, ignore_errors=True)
    env = dict(os.environ, PATH="/usr/bin:/bin:" + os.environ.get("PATH", ""))
    cmd = ["/usr/bin/python3", SIMULATE, "--scenario", os.path.join(REPO, "config", "sim", case.name + ".yaml"),
           "--seed", str(case.render_seed), "--out", tmp, "--quiet"]
    with open(log, "w") as f:
        rc = subprocess.call(cmd, stdout=f, stderr=subprocess.STDOUT, env=env)
    if rc != 0 or not sim_ready(tmp, case.render_seed):
        raise RuntimeError(f"rendering {case.name} failed (exit {rc}, log {log})")
    shutil.rmtree(final, ignore_errors=True)
    os.rename(tmp, final)
    return final


_TIME_KEYS = {"User time (seconds)": "user_s", "System time (seconds)": "sys_s",
              "Maximum resident set size (kbytes)": "rss_kb", "Elapsed (wall clock) time (h:mm:ss or m:ss)": "wall"}


def parse_time_v(path):
    out = {}
    try:
        with open(path) as f:
            for line in f:
                k, _, v = line.strip().rpartition(": ")
                if k in _TIME_KEYS:
                    out[_TIME_KEYS[k]] = v.strip()
    except OSError:
        return {}
    res = {}
    if "user_s" in out and "sys_s" in out:
        res["cpu_s"] = float(out["user_s"]) + float(out["sys_s"])
    if "rss_kb" in out:
        res["peak_rss_mb"] = float(out["rss_kb"]) / 1024.0
    if "wall" in out:
        parts = [float(p) for p in out["wall"].split(":")]
        w = 0.0
        for p in parts:
            w = w * 60 + p
        res["wall_s"] = w
    return res


# A run's facts from td_vio_run's summary.json: (key in the run's results, key in summary.json).
SUMMARY_KEYS = (("frames_in", "images_in"), ("frames_estimated", "estimated"), ("resets", "resets"),
                ("data_s", "data_s"), ("process_s", "wall_s"), ("realtime_factor", "realtime_factor"),
                ("first_estimate_s", "time_to_first_estimate_s"), ("coverage", "coverage"),
                ("runner_ate_m", "ate_m"))


def summary_facts(summary):
    """The run facts of td_vio_run's summary.json; none without one (a run that failed early, an
    older runner or another estimator: the table says "-")."""
    if summary is None:
        return {}
    res = {key: summary.get(src) for key, src in SUMMARY_KEYS}
    td = summary.get("final_td_s")
    res["runner_final_td_ms"] = None if td is None else 1e3 * td
    return res


def snapshot_runner(runner, dest):
    """Copies td_vio_run and the package's shared libraries (found beside it in devel/lib), so a
    rebuild during a long sweep does not mix two builds. Returns (binary, LD_LIBRARY_PATH)."""
    import glob
    lib_dir = os.path.dirname(os.path.dirname(os.path.realpath(runner)))
    shutil.rmtree(dest, ignore_errors=True)
    os.makedirs(dest)
    for so in glob.glob(os.path.join(lib_dir, "lib*.so*")):
        shutil.copy2(so, dest)
    binary = os.path.join(dest, os.path.basename(runner))
    shutil.copy2(runner, binary)
    return binary, dest


def run_one(case, mode, run_dir, runner, extra_args, lib_path=None):
    """td_vio_run on one case and mode under /usr/bin/time -v; returns runner and resource facts."""
    shutil.rmtree(run_dir, ignore_errors=True)
    os.makedirs(run_dir)
    cmd = ["/usr/bin/time", "-v", "-o", os.path.join(run_dir, "time.txt"), runner, "--config", case.config,
           "--bag", case.bag, "--out", run_dir, "--gt", case.gt, "--td-mode", mode] + list(extra_args)
    t0 = time.time()
    with open(os.path.join(run_dir, "run.log"), "w") as f:
        f.write("# " + " ".join(cmd[4:]) + "\n")
        f.flush()
        env = dict(os.environ)
        if lib_path:
            env["LD_LIBRARY_PATH"] = lib_path + (":" + env["LD_LIBRARY_PATH"] if env.get("LD_LIBRARY_PATH") else "")
        rc = subprocess.call(cmd, stdout=f, stderr=subprocess.STDOUT, cwd=REPO, env=env)
    res = {"exit": rc, "elapsed_s": time.time() - t0}
    res.update(summary_facts(trun.read_summary(run_dir)))
    res.update(parse_time_v(os.path.join(run_dir, "time.txt")))
    return res


def evaluate_dir(case, est_file, out_dir, td_bias=None, timing=None, segments=tev.DEFAULT_SEGMENTS, settle_s=5.0,
                 restamp_s=0.0):
    return tev.evaluate_run(est_file, case.gt, td_bias_path=td_bias, timing_path=timing,
                            td_truth=tev.parse_td_truth(case.td_truth) if td_bias else None, out_dir=out_dir,
                            segments=segments, settle_s=settle_s, title=f"{case.name} {os.path.basename(out_dir)}",
                            restamp_s=restamp_s)


def baseline_td(base_dir, case, default):
    """The baseline's own td for re-stamping its poses: <base>/<case>/td.txt (its estimate, in s,
    e.g. from its log) or the --baseline-td value; None when neither is given."""
    f = os.path.join(base_dir, case.name, "td.txt")
    if os.path.exists(f):
        with open(f) as fh:
            text = fh.read().strip()
        try:
            return tev.parse_offset(text)
        except ValueError:
            raise tio.InputError(f"{f}: expected the baseline's td in s (0.06) or ms (60ms), got {text!r}")
    return default


class Progress:
    """One-line progress bar on stderr (a line per step when stderr is not a terminal)."""

    def __init__(self, total, enabled=True):
        self.total, self.done, self.t0 = max(total, 1), 0, time.time()
        self.enabled = enabled
        self.tty = sys.stderr.isatty()

    def _line(self, label):
        frac = self.done / self.total
        el = time.time() - self.t0
        eta = el / frac - el if frac > 0 else float("nan")
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        eta_s = f"{int(eta // 60)}:{int(eta % 60):02d}" if eta == eta else "?"
        return (f"[{bar}] {self.done}/{self.total} {int(el // 60)}:{int(el % 60):02d} elapsed, eta {eta_s}  "
                f"{label}")

    def show(self, label):
        if not self.enabled:
            return
        if self.tty:
            sys.stderr.write("\r\033[K" + self._line(label)[:150])
        else:
            sys.stderr.write(self._line(label) + "\n")
        sys.stderr.flush()

    def step(self, label):
        self.done += 1
        self.show(label)

    def close(self):
        if self.enabled and self.tty:
            sys.stderr.write("\n")


def _fmt(v, spec, missing="-"):
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return missing
    return format(v, spec)


def row_of(case, mode, ev, run, status):
    r = {"case": case.name, "what": case.what, "td_true_ms": case.td_label, "mode": mode, "status": status,
         "seed": case.seed, "render_seed": case.render_seed}
    if ev:
        r.update({"ate_se3_m": ev["ate_se3"]["rmse"], "ate_sim3_m": ev["ate_sim3"]["rmse"], "scale": ev["scale"],
                  "ate_rot_deg": ev["ate_se3"]["rot_rmse_deg"], "poses": ev["matched"],
                  "drift_pct": ev.get("drift_pct"), "rpe_rot_deg_per_m": ev.get("rpe_rot_deg_per_m")})
        for k, rp in ev["rpe"].items():
            r[f"rpe{k}m_trans_m"] = rp["trans_mean"]
            r[f"rpe{k}m_rot_deg"] = rp["rot_mean"]
        td = ev.get("td") or {}
        r["td_rmse_ms"] = td.get("rmse_ms")
        r["td_max_ms"] = td.get("max_abs_ms")
        r["td_all_rmse_ms"] = td.get("all_rmse_ms")
        r["td_all_max_ms"] = td.get("all_max_abs_ms")
        r["td_mean_ms"] = td.get("mean_ms")
        r["td_final_ms"] = td.get("final_ms")
        t = ev.get("timing") or {}
        r["frame_p50_ms"] = t.get("frame_p50_ms")
        r["frame_p95_ms"] = t.get("frame_p95_ms")
    if run:
        for k in ("realtime_factor", "cpu_s", "peak_rss_mb", "resets", "frames_in", "frames_estimated", "wall_s",
                  "first_estimate_s", "coverage"):
            r[k] = run.get(k)
    return r


TABLE = [("case", "case", None), ("true td [ms]", "td_true_ms", None), ("mode", "mode", None),
         ("first estimate [s]", "first_estimate_s", ".2f"), ("coverage", "coverage", ".3f"),
         ("ATE SE(3) [m]", "ate_se3_m", ".3f"), ("ATE Sim(3) [m]", "ate_sim3_m", ".3f"), ("scale", "scale", ".3f"),
         ("RPE 1 m [m]", "rpe1m_trans_m", ".3f"), ("RPE 1 m [deg]", "rpe1m_rot_deg", ".2f"),
         ("drift [%]", "drift_pct", ".2f"), ("td err [ms]", "td_rmse_ms", ".2f"), ("td max [ms]", "td_max_ms", ".1f"),
         ("td err all [ms]", "td_all_rmse_ms", ".2f"), ("td max all [ms]", "td_all_max_ms", ".1f"),
         ("mean td [ms]", "td_mean_ms", ".1f"),
         ("frame p50 [ms]", "frame_p50_ms", ".1f"), ("frame p95 [ms]", "frame_p95_ms", ".1f"),
         ("x real time", "realtime_factor", ".1f"), ("CPU [s]", "cpu_s", ".1f"), ("peak RSS [MB]", "peak_rss_mb", ".0f"),
         ("resets", "resets", "d")]


ATE_COLUMN = [k for _, k, _ in TABLE].index("ate_se3_m")


def markdown_table(rows):
    head = "| " + " | ".join(h for h, _, _ in TABLE) + " |"
    sep = "|" + "|".join("---" if f is None else "---:" for _, _, f in TABLE) + "|"
    lines = [head, sep]
    several_seeds = len({r.get("seed") for r in rows if r.get("render_seed") is not None}) > 1
    for r in rows:
        cells = []
        for _, k, f in TABLE:
            v = r.get(k)
            cells.append(str(v) if f is None else _fmt(v, f))
        if several_seeds and r.get("render_seed") is not None:
            cells[0] += f" (seed {r['seed']})"
        if r.get("status") != "ok":
            cells[ATE_COLUMN] = r["status"].split(":")[0]  # the full message is in the csv and below the table
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_csv(path, rows):
    keys = []
    for r in rows:
        for k in r:
            if k not in keys:
                keys.append(k)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in keys})


def summary_plots(out, rows, modes):
    """ATE per case and mode (bars), and the relative errors of the constant-offset V1_01 flights
    against the offset (the paper's Fig. 5)."""
    from . import plots as tp
    plt = tp.plt
    paths = []
    cases = []
    for r in rows:
        if r["case"] not in cases:
            cases.append(r["case"])
    labels = [m for m in modes] + sorted({r["mode"] for r in rows} - set(modes))
    fig, ax = plt.subplots(figsize=(max(7, 0.9 * len(cases) * max(1, len(labels)) / 2), 4))
    w = 0.8 / max(1, len(labels))
    for j, m in enumerate(labels):
        vals = []
        for c in cases:
            v = [r.get("ate_se3_m") for r in rows if r["case"] == c and r["mode"] == m and r.get("ate_se3_m") is not None]
            vals.append(float(np.mean(v)) if v else np.nan)  # the mean over the seeds
        ax.bar(np.arange(len(cases)) + (j - (len(labels) - 1) / 2) * w, vals, w, label=m)
    ax.set_xticks(np.arange(len(cases)))
    ax.set_xticklabels(cases, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("ATE SE(3) [m]")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("td_vio benchmark: ATE per case and td mode", fontsize=9)
    paths.append(tp._save(fig, os.path.join(out, "summary_ate.png")))
    const = {"v1_01_gs_tdm060": -60, "v1_01_gs_td0": 0, "v1_01_gs_tdp030": 30, "v1_01_gs_tdp060": 60,
             "v1_01_gs_tdp090": 90, "v1_01_gs_tdp120": 120}
    pts = [r for r in rows if r["case"] in const and r.get("rpe1m_trans_m") is not None]
    if len({r["case"] for r in pts}) >= 2:
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
        for m in labels:
            # the mean over the seeds at each offset
            x = sorted({const[r["case"]] for r in pts if r["mode"] == m})
            if not x:
                continue
            at = {o: [r for r in pts if r["mode"] == m and const[r["case"]] == o] for o in x}
            axes[0].plot(x, [np.mean([r["rpe1m_trans_m"] for r in at[o]]) for o in x], "o-", label=m)
            axes[1].plot(x, [np.mean([r["rpe1m_rot_deg"] for r in at[o]]) for o in x], "o-", label=m)
        axes[0].set_ylabel("relative translation error over 1 m [m]")
        axes[1].set_ylabel("relative rotation error over 1 m [deg]")
        for ax in axes:
            ax.set_xlabel("simulated time offset [ms]")
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=8)
        fig.suptitle("V1_01-like 60 s flights: relative errors against the time offset", fontsize=9)
        paths.append(tp._save(fig, os.path.join(out, "summary_rpe_vs_td.png")))
    return paths


def describe_machine():
    cpu = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f} at the end"


def describe_runner(runner):
    """The commit the runner was built from is not recorded; give the repository's and the build's
    time (the newest of the binary and its libraries)."""
    try:
        head = subprocess.run(["git", "-C", REPO, "log", "-1", "--format=%h %cI"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        head = "unknown commit"
    import glob
    lib_dir = os.path.dirname(os.path.dirname(os.path.realpath(runner)))
    newest = max([os.path.getmtime(runner)] + [os.path.getmtime(f) for f in glob.glob(os.path.join(lib_dir, "lib*.so*"))])
    built = time.strftime("%Y-%m-%d %H:%M", time.gmtime(newest))
    return f"repository at {head}, td_vio_run built {built} UTC"


def find_baseline(base_dir, case):
    for cand in (os.path.join(base_dir, case.name, "vins_result_no_loop.csv"), os.path.join(base_dir, case.name + ".csv")):
        if os.path.exists(cand):
            return cand
    return None


def make_parser():
    ap = argparse.ArgumentParser(prog="benchmark", description=(
        "td_vio's sweep: simulated flights with time offsets 0/+30/+60/+90/+120/-60 ms, a varying one and "
        "rolling vs global shutter, and the real EuRoC calibration bags at 0 and +60 ms, each with per-frame, "
        "single and no td estimation. Prints one table and writes it (markdown, csv) with plots."))
    ap.add_argument("--short", action="store_true", help="CI variant: 20 s ci_* flights and april_c+60, per-frame and single td")
    ap.add_argument("--out", help="results folder (default output/benchmark, output/benchmark_short with --short)")
    ap.add_argument("--data", help="where simulated datasets are rendered (default <out>/data)")
    ap.add_argument("--sim-cache", action="append", default=[],
                    help="folder with already rendered <scenario>_seed<n>/ or <scenario>/ datasets, used when their "
                         "info.yaml has the case's simulator seed; repeatable")
    ap.add_argument("--cases", help="comma-separated subset of cases (scenario names, april_c0, april_c+60)")
    ap.add_argument("--modes", help="comma-separated td modes (per-frame,single,off)")
    ap.add_argument("--baseline", help="folder with another estimator's <case>/vins_result_no_loop.csv (or <case>.csv)")
    ap.add_argument("--baseline-name", help="its name in the table (default: the folder's name)")
    ap.add_argument("--baseline-td", help="the baseline's td (s or ms) for all cases: it stamps poses with the recorded "
                                          "image time, so they are re-stamped by it; <case>/td.txt overrides per case")
    ap.add_argument("--runner", default=trun.find_runner(),
                    help=f"td_vio_run binary (default %(default)s; ${trun.ENV} sets it)")
    ap.add_argument("--runner-arg", action="append", default=[], help="extra td_vio_run argument; repeatable")
    ap.add_argument("--seeds", default="0",
                    help="sweep seeds, e.g. 0,1,2 or 0-2 (default 0): each simulated case is rendered per seed with "
                         "its own simulator seed; with several, a table of mean and worst per case follows")
    ap.add_argument("--jobs", type=int, default=1, help="runs in parallel (default 1; >1 skews timing and CPU numbers)")
    ap.add_argument("--settle", type=float, default=5.0, help="td error counted from this many s after the first estimate")
    ap.add_argument("--no-snapshot", action="store_true",
                    help="run td_vio_run in place instead of from a copy made at the start")
    ap.add_argument("--no-progress", action="store_true")
    return ap


class SetupError(Exception):
    """What the sweep cannot run without: main prints it and exits 2."""


class Sweep:
    """One invocation, checked: its cases (one per sweep seed; a real bag once), td modes,
    folders and baseline."""

    def __init__(self, ap, args):
        self.args = args
        self.out = os.path.abspath(args.out or os.path.join(REPO, "output", "benchmark_short" if args.short else "benchmark"))
        self.data_root = os.path.abspath(args.data or os.path.join(self.out, "data"))
        self.modes = tuple(m.strip() for m in args.modes.split(",")) if args.modes else (SHORT_MODES if args.short else MODES)
        bad = [m for m in self.modes if m not in MODES]
        if bad:
            ap.error(f"--modes: unknown mode(s) {', '.join(bad)} (choose from {', '.join(MODES)})")
        if not trun.is_runner(args.runner):
            raise SetupError(trun.missing_runner_message(args.runner))
        if not os.path.exists("/usr/bin/time"):
            raise SetupError("/usr/bin/time (GNU time) is needed for CPU time and peak RSS")
        try:
            self.seeds = parse_seeds(args.seeds)
        except ValueError:
            ap.error(f"--seeds: expected e.g. 0,1,2 or 0-2, got {args.seeds!r}")
        self.base_cases = build_cases(args.short, [c.strip() for c in args.cases.split(",")] if args.cases else None)
        # A real bag is the same data under every seed (and the runs are deterministic): once.
        self.cases = [c.with_seed(sd) for sd in self.seeds for c in self.base_cases
                      if c.kind == "sim" or sd == self.seeds[0]]
        self.multi = len(self.seeds) > 1
        for c in self.cases:
            if c.kind == "real" and not os.path.exists(c.bag):
                raise SetupError(f"{c.bag}: no such file (set TD_VIO_SHARED_DATA)")
        if args.baseline and not os.path.isdir(args.baseline):
            raise SetupError(f"{args.baseline}: no such folder (--baseline)")
        self.base_name = args.baseline_name or (os.path.basename(os.path.normpath(args.baseline)) if args.baseline else None)
        try:
            self.base_td = tev.parse_offset(args.baseline_td) if args.baseline_td else None
        except ValueError:
            ap.error(f"--baseline-td: expected an offset in s (0.06) or ms (60ms), got {args.baseline_td!r}")

    @staticmethod
    def key(c):
        return (c.name, c.seed)

    def run_dir(self, c, sub):
        return os.path.join(self.out, c.name, f"seed{c.seed}", sub) if self.multi else os.path.join(self.out, c.name, sub)

    def baseline_of(self, c):
        """The baseline's run of case c, if any. A baseline folder holds one run per case: compared on
        the first seed's render only."""
        if self.args.baseline and c.seed == self.seeds[0]:
            return find_baseline(self.args.baseline, c)
        return None


def find_renders(sweep):
    """Takes finished renders of the simulated cases from --sim-cache or the data folder; returns
    the cases still to render."""
    to_render = []
    for c in sweep.cases:
        if c.kind != "sim":
            continue
        for d in ([os.path.join(x, n) for x in sweep.args.sim_cache for n in (data_name(c), c.name)] +
                  [os.path.join(sweep.data_root, data_name(c))]):
            if sim_ready(d, c.render_seed):
                c.data_dir = os.path.abspath(d)
                break
        if c.data_dir is None:
            to_render.append(c)
    return to_render


def render_and_run(sweep, to_render, runner, lib_path, prog):
    """Renders the missing cases, then runs td_vio_run on every case and mode, --jobs at a time.
    Returns (render errors by case key, run results by case key + mode)."""
    failed_render = {}
    with cf.ThreadPoolExecutor(max_workers=max(1, sweep.args.jobs)) as pool:
        futs = {pool.submit(render, c, sweep.data_root, os.path.join(sweep.data_root, data_name(c) + ".render.log")): c
                for c in to_render}
        for f in cf.as_completed(futs):
            c = futs[f]
            try:
                c.data_dir = f.result()
            except RuntimeError as e:
                failed_render[sweep.key(c)] = str(e)
            prog.step(f"rendered {data_name(c)}")

        jobs = {}
        for c in sweep.cases:
            for m in sweep.modes:
                if sweep.key(c) in failed_render:
                    continue
                jobs[sweep.key(c) + (m,)] = pool.submit(run_one, c, m, sweep.run_dir(c, m), runner,
                                                        sweep.args.runner_arg, lib_path)
        results = {}
        for f in cf.as_completed(list(jobs.values())):
            k = next(k for k, v in jobs.items() if v is f)
            results[k] = f.result()
            prog.step(f"ran {k[0]}" + (f" seed {k[1]}" if sweep.multi else "") + f" {k[2]}")
    return failed_render, results


def run_row(sweep, c, m, run):
    """The row of td_vio's run on case c in mode m, evaluated unless it failed or estimated nothing."""
    run_dir = sweep.run_dir(c, m)
    est = os.path.join(run_dir, "vins_result_no_loop.csv")
    ev, status = None, "ok"
    if run["exit"] != 0:
        status = f"run failed (exit {run['exit']})"
    elif run.get("frames_estimated") == 0:
        status = "no pose estimated"
    else:
        try:
            ev = evaluate_dir(c, est, run_dir, td_bias=os.path.join(run_dir, "td_bias.csv"),
                              timing=os.path.join(run_dir, "timing.csv"), settle_s=sweep.args.settle)
        except (tio.InputError, tm.EvaluationError) as e:
            status = f"evaluation failed: {e}"
    row = row_of(c, m, ev, run, status)
    if status != "ok":
        row["ate_se3_m"] = None
    return row


def baseline_row(sweep, c, est):
    """The row of the baseline's run `est` on case c, re-stamped by its td when it has one."""
    ev, status, td_b = None, "ok", None
    try:
        td_b = baseline_td(sweep.args.baseline, c, sweep.base_td)
        ev = evaluate_dir(c, est, sweep.run_dir(c, "baseline_" + sweep.base_name), restamp_s=td_b or 0.0)
    except (tio.InputError, tm.EvaluationError) as e:
        status = f"evaluation failed: {e}"
    label = sweep.base_name + (f" (re-stamped {1e3 * td_b:+.1f} ms)" if td_b else " (as stamped)")
    row = row_of(c, label, ev, None, status)
    row["baseline_restamp_ms"] = None if td_b is None else 1e3 * td_b
    return row


def collect_rows(sweep, failed_render, results, prog):
    rows = []
    for c in sweep.cases:
        for m in sweep.modes:
            if sweep.key(c) in failed_render:
                rows.append(row_of(c, m, None, None, "render failed"))
            else:
                rows.append(run_row(sweep, c, m, results[sweep.key(c) + (m,)]))
        est = sweep.baseline_of(c)
        if est:
            rows.append(baseline_row(sweep, c, est))
            prog.step(f"baseline {c.name}")
    return rows


def report(sweep, rows, t_start, runner_desc):
    """Plots, results.md, results.csv and results.json; returns the header and table to print."""
    args, seeds, modes = sweep.args, sweep.seeds, sweep.modes
    plots = summary_plots(sweep.out, [r for r in rows if r["status"] == "ok"], modes)
    table = markdown_table(rows)
    if sweep.multi:
        table += f"\n\nOver the seeds {','.join(str(x) for x in seeds)} (real bags: once):\n\n" + aggregate_table(rows)
    notes = [f"- {r['case']}" + (f" seed {r['seed']}" if sweep.multi else "") + f" {r['mode']}: {r['status']}"
             for r in rows if r["status"] != "ok"]
    if notes:
        table += "\n\n" + "\n".join(notes)
    elapsed = time.time() - t_start
    base_name = sweep.base_name
    header = (f"td_vio benchmark ({'short' if args.short else 'full'}): {len(sweep.base_cases)} cases x {len(modes)} td modes"
              f" x {len(seeds)} seed(s) (each simulated case rendered with its own simulator seed)"
              f"{', baseline ' + base_name if base_name else ''}; {elapsed / 60:.1f} min on {describe_machine()}; "
              f"{runner_desc}\n"
              "ATE after SE(3)/Sim(3) Umeyama alignment (scale from Sim(3)); RPE: mean over all pose pairs 1 m of "
              "ground-truth path apart; drift: mean translation RPE / length over 1, 2, 5, 10 m segments; td err: RMS of "
              f"td_k - true td and mean td_k from {args.settle:g} s after the first estimate (true td: middle image row's capture time "
              "- stamp); frame: estimator solve + marginalisation per estimated frame; CPU and peak RSS from "
              "/usr/bin/time -v of td_vio_run.")
    with open(os.path.join(sweep.out, "results.md"), "w") as f:
        f.write(header + "\n\n" + table + "\n")
    write_csv(os.path.join(sweep.out, "results.csv"), rows)
    with open(os.path.join(sweep.out, "results.json"), "w") as f:
        json.dump({"rows": rows, "modes": list(modes), "elapsed_s": elapsed, "plots": plots}, f, indent=1)
    return header, table


def main(argv=None):
    ap = make_parser()
    args = ap.parse_args(argv)
    try:
        sweep = Sweep(ap, args)
    except SetupError as e:
        print(f"benchmark: error: {e}", file=sys.stderr)
        return 2
    os.makedirs(sweep.out, exist_ok=True)
    os.makedirs(sweep.data_root, exist_ok=True)
    t_start = time.time()
    runner_desc = describe_runner(args.runner)
    runner, lib_path = args.runner, None
    if not args.no_snapshot:
        runner, lib_path = snapshot_runner(args.runner, os.path.join(sweep.out, "td_vio_run_snapshot"))

    to_render = find_renders(sweep)
    n_base = sum(1 for c in sweep.cases if sweep.baseline_of(c))
    prog = Progress(len(to_render) + len(sweep.cases) * len(sweep.modes) + n_base, enabled=not args.no_progress)
    prog.show("starting")
    failed_render, results = render_and_run(sweep, to_render, runner, lib_path, prog)
    rows = collect_rows(sweep, failed_render, results, prog)
    prog.close()

    header, table = report(sweep, rows, t_start, runner_desc)
    print(header)
    print()
    print(table)
    out, multi = sweep.out, sweep.multi
    print(f"\nresults: {out}/results.md, results.csv, summary_*.png; per run: {out}/<case>/{'seed<n>/' if multi else ''}<mode>/*.png")
    # An estimator that never initialises is a result in the table; a crash or unreadable output is not.
    broken = [r for r in rows if r["status"] not in ("ok", "no pose estimated")]
    return 1 if broken else 0
