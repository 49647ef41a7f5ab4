"""The shipped scenario files are valid, and bad ones are rejected with the
file and the key named."""
from pathlib import Path

import pytest

from td_vio_sim import scenario, trajectory
from td_vio_sim.simulate import make_trajectory
from td_vio_sim.timeoffset import td_per_frame

SIM_DIR = Path(__file__).resolve().parents[2] / "config" / "sim"
FILES = sorted(SIM_DIR.glob("*.yaml"))


def test_required_scenarios_are_shipped():
    by_name = {p.stem: scenario.load(p) for p in FILES}
    gs = {n: s for n, s in by_name.items() if s["camera"]["shutter"] == "global"
          and s["td"]["profile"] == "constant" and not n.startswith("ci_")}
    offsets = sorted(round(s["td"]["value"] * 1000) for s in gs.values()
                     if s["trajectory"].get("sequence") == "V1_01_easy")
    for ms in (0, 30, 60, 90, 120, -60):
        assert ms in offsets, "no V1_01 global-shutter scenario with td %d ms" % ms
    sin = [s for s in by_name.values() if s["td"]["profile"] == "sinusoid"
           and s["td"]["mean"] == 0.04 and s["td"]["amplitude"] == 0.025
           and s["td"]["period"] == 12.0 and s["td"]["jitter"] == 0.001]
    assert sin
    rs = [s for s in by_name.values() if s["camera"]["shutter"] == "rolling"
          and s["camera"]["readout_time"] == 0.03 and s["td"]["value"] == 0.06]
    assert rs and any(s["trajectory"].get("sequence") in ("V1_03_difficult", "MH_04_difficult")
                      for s in rs)
    ci = [s for n, s in by_name.items() if n.startswith("ci_")]
    assert len(ci) >= 3 and all(15.0 <= s["trajectory"]["duration"] <= 25.0 for s in ci)


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_scenario_file_is_valid(path):
    sc = scenario.load(path)
    tr = make_trajectory(sc, 0)          # the window lies inside the ground truth
    assert tr.duration > 1.0
    n = int(tr.duration * sc["camera"]["rate_hz"])
    import numpy as np
    td = td_per_frame(sc["td"], np.arange(n) / sc["camera"]["rate_hz"], np.random.default_rng(0))
    assert np.abs(td).max() <= 0.2


@pytest.mark.parametrize("text, key", [
    ("trajectory: {type: euroc, sequence: V1_01_easy, strat: 3}", "trajectory: unknown key 'strat'"),
    ("trajectory: {type: euroc}", "trajectory.sequence"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\ncamera: {shutter: rolling}", "camera.readout_time"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\ntd: {profile: constant, value: 0.3}", "td.value"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\ntd: {profile: wobble}", "td.profile"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\nimu: {bias_acc: [1, 2]}", "imu.bias_acc"),
    ("trajectory: {type: euroc, sequence: V1_01_easy, duration: fast}", "trajectory.duration"),
    ("trajectory: [1, 2]", "trajectory"),
    ("trajectory: {type: euroc, sequence: V1_01_easy", "not valid YAML"),
])
def test_bad_scenario_names_file_and_key(tmp_path, text, key):
    p = tmp_path / "broken.yaml"
    p.write_text(text)
    with pytest.raises(scenario.ScenarioError) as e:
        scenario.load(p)
    assert str(p) in str(e.value) and key in str(e.value)


def test_unknown_sequence_and_window_outside_ground_truth():
    with pytest.raises(FileNotFoundError, match="V9_99"):
        trajectory.from_euroc("V9_99")
    with pytest.raises(ValueError, match="window"):
        trajectory.from_euroc("V1_02_medium", start=80.0, duration=20.0)
