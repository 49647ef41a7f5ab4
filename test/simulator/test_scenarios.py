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
    ("trajectory: {type: handheld}", "trajectory.duration"),
    ("trajectory: {type: handheld, duration: 5, height: [1.6, 1.2]}", "trajectory.height"),
    ("trajectory: {type: synthetic, duration: 5}\nimu: {source: recorded}", "imu.source"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\nimu: {source: recorded, noise_model: custom,"
     " acc_n: 0.1, gyr_n: 0.01, acc_w: 0.001, gyr_w: 0.0001}", "imu.noise_model"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\nimu: {noise_model: custom, acc_n: 0.1}", "imu.gyr_n"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\nimu: {acc_n: 0.1}", "imu.acc_n"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\nimu: {bias_gyro: randm}", "imu.bias_gyro"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\nimu: {duplicate_fraction: 0.5}", "imu.duplicate_fraction"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\ncamera: {interval_jitter: 0.03}", "camera.interval_jitter"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\ncamera: {model: pinhole, width: 640}", "camera.height"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\ncamera: {fx: 400}", "camera.fx"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\ncamera: {model: pinhole, width: 64, height: 36,"
     " fx: 46, fy: 46, cx: 32, cy: 18, T_b_c: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1]}",
     "camera.T_b_c"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\ncamera: {model: fisheye}", "camera.model"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\nscene: {room_texture: wallpaper}", "scene.room_texture"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\nscene: {posters: 40}", "scene.posters"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\nvins: {max_cnt: 0}", "vins.max_cnt"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\nvins: {mx_cnt: 20}", "vins: unknown key 'mx_cnt'"),
    ("trajectory: {type: euroc, sequence: V1_01_easy}\nvins: {td: 0.8}", "vins.td"),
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


FLIGHTS = ["MH_03_medium", "MH_04_difficult", "MH_05_difficult", "V1_01_easy", "V1_02_medium",
           "V1_03_difficult", "V2_01_easy", "V2_02_medium", "V2_03_difficult"]


@pytest.mark.parametrize("sequence", FLIGHTS)
def test_real_imu_scenarios_start_shortly_before_take_off(sequence):
    """real_imu_<flight>_td0 / _tdp060: the recorded IMU, 60 s, and about 1.5 s
    of standstill before the first motion."""
    short = sequence[:5].lower()
    by_td = {}
    for tag in ("td0", "tdp060"):
        sc = scenario.load(SIM_DIR / ("real_imu_%s_%s.yaml" % (short, tag)))
        assert sc["imu"]["source"] == "recorded"
        assert sc["trajectory"]["sequence"] == sequence and sc["trajectory"]["duration"] == 60.0
        by_td[tag] = sc
    assert by_td["td0"]["td"]["value"] == 0.0 and by_td["tdp060"]["td"]["value"] == 0.06
    sc = by_td["td0"]
    tr = make_trajectory(sc, 0)
    t_first_image = tr.t_begin + 0.25
    assert 1.0 <= trajectory.first_motion(tr) - t_first_image <= 2.0


def test_ci_real_imu_and_handheld_scenarios_are_shipped():
    for tag, td in (("td0", 0.0), ("tdp060", 0.06)):
        sc = scenario.load(SIM_DIR / ("ci_real_imu_v1_02_%s.yaml" % tag))
        assert sc["imu"]["source"] == "recorded" and sc["trajectory"]["sequence"] == "V1_02_medium"
        assert sc["trajectory"]["duration"] == 20.0 and sc["td"]["value"] == td
    room, sparse, ci = (scenario.load(SIM_DIR / (n + ".yaml"))
                        for n in ("handheld_room", "handheld_sparse20", "ci_handheld"))
    for sc in (room, sparse, ci):
        assert sc["trajectory"]["type"] == "handheld"
        cam = sc["camera"]
        assert (cam["model"], cam["width"], cam["height"]) == ("pinhole", 640, 360)
        assert 440 <= cam["fx"] == cam["fy"] <= 480 and (cam["cx"], cam["cy"]) == (320.0, 180.0)
        assert cam["rate_hz"] == 20.0 and cam["interval_jitter"] == 0.01
        imu = sc["imu"]
        assert imu["noise_model"] == "custom"
        assert [imu[k] for k in ("acc_n", "gyr_n", "acc_w", "gyr_w")] == [0.1, 0.01, 0.001, 1e-4]
        assert imu["bias_gyro"] == imu["bias_acc"] == "random"
        assert imu["duplicate_fraction"] == 0.01 and 0 < imu["reorder_fraction"] <= 0.002
        assert sc["scene"]["room_texture"] == "plain"
        assert sc["td"]["profile"] == "constant" and abs(sc["td"]["value"]) <= 0.08
    assert room["trajectory"]["duration"] == sparse["trajectory"]["duration"] == 30.0
    assert ci["trajectory"]["duration"] == 20.0 and ci["td"]["value"] == -0.045
    assert room["vins"]["max_cnt"] == ci["vins"]["max_cnt"] == 150 and sparse["vins"]["max_cnt"] == 20


def test_default_vins_yaml_is_unchanged(tmp_path):
    """New vins options at their defaults write VINS-Mono's EuRoC configuration
    exactly as before (the reference is the output of the plain EuRoC camera)."""
    from td_vio_sim import writers
    from td_vio_sim.camera import load_euroc_cam0
    from td_vio_sim.simulate import vins_noise
    sc = scenario.load(SIM_DIR / "ci_v1_01_gs_td0.yaml")
    path = tmp_path / "vins_config.yaml"
    writers.write_vins_yaml(path, load_euroc_cam0(), False, 0.0,
                            settings=dict(sc["vins"], **vins_noise(sc)))
    expected = Path(__file__).resolve().parent / "data" / "vins_config_euroc_cam0.yaml"
    assert path.read_text() == expected.read_text()
