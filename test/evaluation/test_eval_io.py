"""Readers: VINS-Mono csv as td_vio_run writes it, TUM and EuRoC ground truth agree; missing,
empty and malformed files fail with the file and line named and a non-zero exit."""
import subprocess

import numpy as np
import pytest

from eval_helpers import REPO, V1_01_GT
from td_vio_eval import trajectory_io as tio

EVALUATE = REPO / "scripts" / "evaluate"

GOOD = ("1403715275252999936,0.87904,2.18356,0.94821,0.06925,-0.82428,-0.10686,-0.55167,0.00180,-0.00039,-0.00043,\n"
        "1403715275352999936,0.87921,2.18353,0.94823,0.06928,-0.82428,-0.10689,-0.55167,0.00120,-0.00058,0.00034,\n"
        "1403715275453000192,0.87931,2.18343,0.94826,0.06925,-0.82429,-0.10685,-0.55167,0.00080,-0.00196,-0.00009,\n")


def lines_with(i, text):
    ls = GOOD.splitlines(keepends=True)
    ls[i] = text
    return "".join(ls)


def test_vins_csv_layout(tmp_path):
    f = tmp_path / "vins_result_no_loop.csv"
    f.write_text(GOOD)
    tr = tio.read_trajectory(str(f))
    assert tr.format == "csv" and len(tr) == 3
    # ns stamps parsed exactly (float64 of the ns integer would be off by ~100 ns)
    assert tr.t[0] == pytest.approx(1403715275.252999936, abs=1e-9)
    assert tr.q_wxyz[0] == pytest.approx(np.array([0.06925, -0.82428, -0.10686, -0.55167]) / 0.99999, abs=1e-4)
    assert tr.v[2] == pytest.approx([0.00080, -0.00196, -0.00009])
    assert tr.bg is None


def test_euroc_csv_has_biases():
    tr = tio.read_trajectory(str(V1_01_GT))
    assert tr.bg[0] == pytest.approx([-0.00224703, 0.0215352, 0.0770299])
    assert tr.ba[0] == pytest.approx([-0.0180115, 0.0659796, 0.0309774])


@pytest.mark.parametrize("content,line,words", [
    (lines_with(1, "1403715275352999936,0.87921,2.18353\n"), 2, "3 fields"),
    (lines_with(2, "1403715275453000192,0.87931,abc,0.94826,0.06925,-0.82429,-0.10685,-0.55167,0,0,0,\n"), 3,
     "not a number: 'abc'"),
    (lines_with(2, "1403715275052999936,0.87931,2.1,0.94826,0.06925,-0.82429,-0.10685,-0.55167,0,0,0,\n"), 3,
     "not after the previous line"),
    (lines_with(1, "1403715275352999936,0.87921,2.18353,0.94823,0.5,-0.82428,-0.10689,-0.55167,0,0,0,\n"), 2,
     "quaternion norm"),
    (lines_with(1, "1403715275.35,0.87921,2.18353,0.94823,0.06928,-0.82428,-0.10689,-0.55167,0,0,0,\n"), 2,
     "nanoseconds"),
    (lines_with(1, "1403715275352999936,0.87921,2.18353,0.94823,0.06928,-0.82428,-0.10689,-0.55167,0,0,\n"), 2,
     "earlier lines have 11"),
    (lines_with(2, "1403715275453000192,0.87931,nan,0.94826,0.06925,-0.82429,-0.10685,-0.55167,0,0,0,\n"), 3,
     "not finite"),
])
def test_malformed_vins_csv(tmp_path, content, line, words):
    f = tmp_path / "vins_result_no_loop.csv"
    f.write_text(content)
    with pytest.raises(tio.InputError) as e:
        tio.read_trajectory(str(f))
    assert f"{f}:{line}:" in str(e.value) and words in str(e.value)


def test_malformed_tum(tmp_path):
    f = tmp_path / "gt.tum"
    f.write_text("# t x y z qx qy qz qw\n1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 1\n")
    with pytest.raises(tio.InputError, match=r"gt.tum:3: 7 fields"):
        tio.read_trajectory(str(f))


@pytest.mark.parametrize("content", ["", "\n\n", "# only a header\n"])
def test_empty_file(tmp_path, content):
    f = tmp_path / "empty.csv"
    f.write_text(content)
    with pytest.raises(tio.InputError, match="empty file"):
        tio.read_trajectory(str(f))


def test_tables_name_missing_columns_and_short_rows(tmp_path):
    f = tmp_path / "td_bias.csv"
    f.write_text("#stamp_s,t_corrected_s,td_s,bax\n1.0,1.0,0.0,0.1\n")
    with pytest.raises(tio.InputError, match=r"td_bias.csv:1: header lacks column\(s\) bay, baz"):
        tio.read_td_bias(str(f))
    g = tmp_path / "timing.csv"
    g.write_text("#stamp_s,solve_ms,marginalization_ms,iterations,landmarks\n1.0,2.0,0.1,4,0\n2.0,2.0,0.1\n")
    with pytest.raises(tio.InputError, match=r"timing.csv:3: 3 fields, the header \(line 1\) has 5"):
        tio.read_timing(str(g))
    h = tmp_path / "td.csv"
    h.write_text("0,1403715274203000000,1403715274263000000,1403715274263000000,0.06\n")
    with pytest.raises(tio.InputError, match=r"td.csv:1: expected a '#name,name,...' header"):
        tio.read_sim_td(str(h))


def run_evaluate(*args):
    return subprocess.run([str(EVALUATE), *map(str, args)], capture_output=True, text=True)


def test_cli_errors_exit_non_zero(tmp_path):
    missing = tmp_path / "nope.csv"
    p = run_evaluate(missing, "--gt", V1_01_GT)
    assert p.returncode == 2 and f"{missing}: no such file" in p.stderr
    bad = tmp_path / "bad.csv"
    bad.write_text(lines_with(1, "1403715275352999936,0.87921,x,0.94823,0.06928,-0.82428,-0.10689,-0.55167,0,0,0,\n"))
    p = run_evaluate(bad, "--gt", V1_01_GT)
    assert p.returncode == 2 and f"{bad}:2: field 3 of the pose is not a number" in p.stderr
    empty_dir = tmp_path / "run"
    empty_dir.mkdir()
    p = run_evaluate(empty_dir, "--gt", V1_01_GT)
    assert p.returncode == 2 and "folder has none of vins_result_no_loop.csv" in p.stderr
    # a trajectory from another clock: readable, but nothing to compare
    other = tmp_path / "other.csv"
    other.write_text(GOOD.replace("14037152", "15037152"))
    p = run_evaluate(other, "--gt", V1_01_GT)
    assert p.returncode == 2 and "fall inside the ground truth" in p.stderr
