"""The evaluator on real td_vio_run output (a simulated 10 s flight with a +60 ms offset), and the
benchmark end to end on that flight and the real april_c+60 bag, with a baseline folder."""
import csv
import json
import os
import re
import shutil
import subprocess

import numpy as np
import pytest

from eval_helpers import REPO, SHARED, SIM_CASE
from td_vio_eval import benchmark as tbm
from td_vio_eval import evaluate as tev
from td_vio_eval import trajectory_io as tio


def test_vins_csv_of_td_vio_run(sim_run):
    out = sim_run["out"]
    vins = tio.read_trajectory(str(out / "vins_result_no_loop.csv"))
    tum = tio.read_trajectory(str(out / "trajectory.tum"))
    tdb = tio.read_td_bias(str(out / "td_bias.csv"))
    m = re.search(r"(\d+) estimated", sim_run["log"])
    assert vins.format == "csv" and tum.format == "tum"
    assert len(vins) == len(tum) == int(m.group(1)) > 50
    # both files hold the pose at the corrected time t_k + td_k, the csv with 5 decimals
    assert np.max(np.abs(vins.t - tum.t)) < 1e-6
    assert np.max(np.abs(vins.p - tum.p)) <= 6e-6
    dq = np.abs(np.sum(vins.q_wxyz * tum.q_wxyz, axis=1))
    assert np.min(dq) > 1 - 1e-8
    assert vins.v is not None and np.all(np.linalg.norm(vins.v, axis=1) < 5.0)
    # the stamps are the recorded ones plus the estimated offset (+60 ms here)
    assert np.max(np.abs(tdb["t_corrected_s"][-len(vins):] - vins.t)) < 1e-6
    assert np.median(tdb["td_s"][-len(vins):]) == pytest.approx(0.060, abs=0.003)


def test_evaluate_agrees_with_the_runner(sim_run, tmp_path):
    """evo's ATE on the csv equals the runner's own (C++) ATE: same interpolated ground truth,
    same SE(3) alignment, up to the csv's 5 decimals."""
    runner_ate = float(re.search(r"ATE \(SE\(3\)-aligned, \d+ poses\): ([0-9.]+) m", sim_run["log"]).group(1))
    p = subprocess.run([str(REPO / "scripts" / "evaluate"), str(sim_run["out"]), "--gt", str(sim_run["gt"]),
                        "--td-true", str(sim_run["data"] / "td.csv"), "--out", str(tmp_path), "--json"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    assert res["ate_se3"]["rmse"] == pytest.approx(runner_ate, abs=1.5e-3)
    assert res["ate_se3"]["rmse"] < 0.05
    assert res["scale"] == pytest.approx(1.0, abs=0.05)
    assert res["td"]["rmse_ms"] < 5.0 and res["td"]["mean_ms"] == pytest.approx(60.0, abs=3.0)
    assert res["timing"]["frame_p50_ms"] > 0
    # the runner's own summary, carried over: this flight (V1_01) stands on the ground at first
    # and starts from rest 0.5 s after the first image (coverage 0.95 of the 10 s)
    summary = json.loads((sim_run["out"] / "summary.json").read_text())
    assert res["run"]["time_to_first_estimate_s"] == pytest.approx(summary["time_to_first_estimate_s"], abs=1e-6)
    assert res["run"]["time_to_first_estimate_s"] < 0.75
    assert res["run"]["coverage"] == pytest.approx(summary["coverage"], abs=1e-6) and res["run"]["coverage"] > 0.93
    assert res["run"]["resets"] == 0
    for name in ("top_view", "error", "td", "biases"):
        png = tmp_path / f"{name}.png"
        assert png.stat().st_size > 10000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # TUM ground truth of the same flight (no biases) gives the same ATE
    tum_gt = tev.evaluate_run(str(sim_run["out"] / "trajectory.tum"), str(sim_run["data"] / "groundtruth.tum"))
    assert tum_gt["ate_se3"]["rmse"] == pytest.approx(res["ate_se3"]["rmse"], abs=2e-4)


def test_short_case_list():
    cases = tbm.build_cases(short=True)
    assert [c.name for c in cases] == ["ci_v1_01_gs_tdp060", "ci_v1_01_gs_td_sin40", "ci_v1_03_rs30_td60", "april_c+60"]
    full = tbm.build_cases(short=False)
    names = [c.name for c in full]
    for n in ("v1_01_gs_td0", "v1_01_gs_tdp030", "v1_01_gs_tdp060", "v1_01_gs_tdp090", "v1_01_gs_tdp120",
              "v1_01_gs_tdm060", "v1_01_gs_td_sin40", "v1_03_gs_td60", "v1_03_rs30_td60", "april_c0", "april_c+60"):
        assert n in names
        assert n.startswith("april") or (REPO / "config" / "sim" / f"{n}.yaml").exists()


def test_every_case_and_seed_has_its_own_render_seed():
    names = [c.name for c in tbm.build_cases(short=False) + tbm.build_cases(short=True) if c.kind == "sim"]
    seeds = [tbm.render_seed(n, s) for s in range(3) for n in names]
    assert len(set(seeds)) == len(seeds)
    assert tbm.parse_seeds("0-2") == [0, 1, 2] and tbm.parse_seeds("4,1") == [4, 1]
    for bad in ("", "a", "1,1", "-1"):
        with pytest.raises(ValueError):
            tbm.parse_seeds(bad)


def test_aggregate_table_gives_mean_and_worst_and_counts_failures():
    rows = [{"case": "c", "td_true_ms": "+60", "mode": "per-frame", "status": "ok", "ate_se3_m": a, "coverage": cov,
             "resets": n} for a, cov, n in ((0.010, 0.98, 0), (0.030, 0.90, 1))]
    rows.append({"case": "c", "td_true_ms": "+60", "mode": "per-frame", "status": "no pose estimated", "resets": 0})
    line = tbm.aggregate_table(rows).splitlines()[2]
    cells = [x.strip() for x in line.strip("|").split("|")]
    assert cells[:5] == ["c", "+60", "per-frame", "3", "2"]
    assert "0.020 / 0.030" in cells  # ATE: mean, worst = largest
    assert "0.940 / 0.900" in cells  # coverage: worst = smallest
    assert cells[-1] == "1"


def test_benchmark_end_to_end(sim_run, tmp_path):
    if not (SHARED / "euroc_imu_april" / "april_c+60.bag").exists():
        pytest.fail("shared EuRoC April bags not found (../shared/data beside the repository)")
    # The baseline: td_vio's own run written as VINS-Mono writes its poses, with the recorded image
    # stamp (60 ms before the time the pose describes), and its td (60 ms) beside it: re-stamped by
    # that td it must score exactly as td_vio's run does.
    base = tmp_path / "vins_mono"
    (base / SIM_CASE).mkdir(parents=True)
    with open(sim_run["out"] / "vins_result_no_loop.csv") as src, \
            open(base / SIM_CASE / "vins_result_no_loop.csv", "w") as dst:
        for line in src:
            stamp, rest = line.split(",", 1)
            dst.write("%d,%s" % (int(stamp) - 60_000_000, rest))
    (base / SIM_CASE / "td.txt").write_text("60ms\n")
    out = tmp_path / "results"
    p = subprocess.run([str(REPO / "scripts" / "benchmark"), "--short", "--cases", f"{SIM_CASE},april_c+60",
                        "--modes", "per-frame", "--sim-cache", str(sim_run["cache"]), "--baseline", str(base),
                        "--out", str(out)], capture_output=True, text=True, timeout=400)
    assert p.returncode == 0, p.stdout + p.stderr
    # progress bar on stderr, one table on stdout
    assert "[" in p.stderr and "3/3" in p.stderr
    assert "| case | true td [ms] | mode | first estimate [s] | coverage | ATE SE(3) [m]" in p.stdout
    with open(out / "results.csv") as f:
        rows = {(r["case"], r["mode"]): r for r in csv.DictReader(f)}
    restamped = "vins_mono (re-stamped +60.0 ms)"
    assert set(rows) == {(SIM_CASE, "per-frame"), (SIM_CASE, restamped), ("april_c+60", "per-frame")}
    assert all(r["status"] == "ok" for r in rows.values())
    sim, april, baseline = rows[(SIM_CASE, "per-frame")], rows[("april_c+60", "per-frame")], rows[(SIM_CASE, restamped)]
    # the baseline is evaluated like td_vio's runs and re-stamped: td_vio's run, evaluated directly
    direct = tev.evaluate_run(str(sim_run["out"] / "vins_result_no_loop.csv"), str(sim_run["gt"]))
    assert float(baseline["ate_se3_m"]) == pytest.approx(direct["ate_se3"]["rmse"], rel=1e-6)
    assert float(baseline["rpe1m_trans_m"]) == pytest.approx(direct["rpe"]["1"]["trans_mean"], rel=1e-6)
    assert float(baseline["baseline_restamp_ms"]) == pytest.approx(60.0)
    # as stamped, the 60 ms mislabelling alone costs accuracy
    as_stamped = tev.evaluate_run(str(base / SIM_CASE / "vins_result_no_loop.csv"), str(sim_run["gt"]))
    assert as_stamped["ate_se3"]["rmse"] > 1.2 * direct["ate_se3"]["rmse"]
    assert baseline["cpu_s"] == "" and baseline["td_rmse_ms"] == "" and baseline["coverage"] == ""
    # td_vio's own rows: plausible accuracy and every resource column filled
    assert float(sim["ate_se3_m"]) < 0.05 and abs(float(sim["td_mean_ms"]) - 60.0) < 3.0
    # td over every frame includes the start at the YAML's td (0 here): its largest error is the offset
    assert float(sim["td_all_max_ms"]) >= float(sim["td_max_ms"]) and float(sim["td_all_rmse_ms"]) >= float(sim["td_rmse_ms"])
    assert float(sim["td_all_max_ms"]) == pytest.approx(60.0, abs=5.0)
    assert int(sim["render_seed"]) == tbm.render_seed(SIM_CASE, 0) and sim["seed"] == "0"
    # the 10 s clip takes off at 4.2 s; td_vio starts from rest on the ground, 0.5 s after the first image
    assert float(sim["first_estimate_s"]) < 0.75 and float(sim["coverage"]) > 0.93
    # The default path on the real april bag (initialiser start), measured: ATE 0.0119 m (0.0131
    # without landmark copies), td mean 59.4-59.6 ms, first estimate 2.50 s, coverage 0.948 (a
    # deterministic run). Bounds: ATE 25 % above,
    # td within 3 ms, the start one initialiser attempt (0.2 s) and a frame later, coverage 0.015 below.
    print("april_c+60 from the initialiser: ATE %s m, td mean %s ms, first estimate %s s, coverage %s" % (
        april["ate_se3_m"], april["td_mean_ms"], april["first_estimate_s"], april["coverage"]))
    assert float(april["ate_se3_m"]) < 0.0149 and abs(float(april["td_mean_ms"]) - 60.0) < 3.0
    assert float(april["first_estimate_s"]) < 2.75 and float(april["coverage"]) > 0.933
    assert float(april["scale"]) == pytest.approx(1.0, abs=0.2)
    for r in (sim, april):
        assert float(r["cpu_s"]) > 0.5 and 20 < float(r["peak_rss_mb"]) < 4000
        assert 0 < float(r["frame_p50_ms"]) <= float(r["frame_p95_ms"])
        assert float(r["realtime_factor"]) > 0
    md = (out / "results.md").read_text()
    assert md.count("\n| ") == 4  # header + 3 rows
    for f in ("summary_ate.png",):
        assert (out / f).stat().st_size > 10000
    for sub in (f"{SIM_CASE}/per-frame", "april_c+60/per-frame"):
        for name in ("top_view", "error", "td", "biases"):
            assert (out / sub / f"{name}.png").stat().st_size > 10000, (sub, name)
    assert (out / SIM_CASE / "baseline_vins_mono" / "top_view.png").exists()
    assert not (out / "data").exists() or not any((out / "data").iterdir())  # the cached render was used


def test_offsets_in_seconds_or_milliseconds():
    assert tev.parse_offset("0.06") == pytest.approx(0.06) and tev.parse_offset("-45ms") == pytest.approx(-0.045)
    for bad in ("", "60 s", "nan", "abc"):
        with pytest.raises(ValueError):
            tev.parse_offset(bad)
    p = subprocess.run([str(REPO / "scripts" / "evaluate"), "x.csv", "--gt", "y.csv", "--restamp", "soon"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "--restamp: expected an offset" in p.stderr, p.stderr


def test_summary_plots_take_several_seeds_per_offset(tmp_path):
    rows = [{"case": c, "mode": "per-frame", "ate_se3_m": 0.01 * (i + 1), "rpe1m_trans_m": 0.01, "rpe1m_rot_deg": 0.1}
            for c in ("v1_01_gs_td0", "v1_01_gs_tdp060") for i in range(3)]
    paths = tbm.summary_plots(str(tmp_path), rows, ("per-frame",))
    assert {os.path.basename(p) for p in paths} == {"summary_ate.png", "summary_rpe_vs_td.png"}
