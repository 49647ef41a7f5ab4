"""The evaluator on real EuRoC V1_01 ground truth moved by a known SE(3)/Sim(3) and perturbed by
known noise: ATE, scale and RPE come out as the noise model predicts."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eval_helpers import V1_01_GT, write_tum, write_vins_csv
from td_vio_eval import evaluate as tev
from td_vio_eval import trajectory_io as tio
from td_vio_eval import metrics as tm

SIGMA = 0.01  # position noise per axis [m]


@pytest.fixture(scope="module")
def gt():
    g = tio.read_trajectory(str(V1_01_GT))
    assert len(g) == 2895 and g.bg is not None
    return g


def moved(gt, rng, scale=1.0, sigma=SIGMA, rot_noise_deg=0.0):
    """Estimate = scale * (R gt + t) + noise: a rigid (or similar) copy in another world frame."""
    R = Rotation.from_euler("zyx", [47.0, -8.0, 12.0], degrees=True)
    t = np.array([3.0, -1.5, 0.7])
    p = scale * (R.apply(gt.p) + t) + rng.normal(0.0, sigma, gt.p.shape)
    q = R * Rotation.from_quat(gt.q_wxyz[:, [1, 2, 3, 0]])
    if rot_noise_deg:
        axes = rng.normal(size=(len(gt), 3))
        axes /= np.linalg.norm(axes, axis=1)[:, None]
        q = q * Rotation.from_rotvec(np.deg2rad(rot_noise_deg) * axes)
    return p, q.as_quat()[:, [3, 0, 1, 2]]


def test_ate_se3_recovers_the_noise_level(gt, tmp_path):
    rng = np.random.default_rng(1)
    p, q = moved(gt, rng)
    f = tmp_path / "vins_result_no_loop.csv"
    write_vins_csv(f, gt.t, p, q)
    res = tev.evaluate_run(str(f), str(V1_01_GT))
    assert res["matched"] == len(gt)
    # RMS of a 3D N(0, sigma^2 I) error is sigma*sqrt(3); 2895 poses give ~1 % spread.
    assert res["ate_se3"]["rmse"] == pytest.approx(SIGMA * np.sqrt(3), rel=0.04)
    assert res["scale"] == pytest.approx(1.0, abs=2e-3)
    # the rigid motion itself must not show up: no rotation error beyond the alignment's own
    assert res["ate_se3"]["rot_rmse_deg"] < 0.05


def test_sim3_alignment_finds_the_scale(gt, tmp_path):
    rng = np.random.default_rng(2)
    s = 1.25
    p, q = moved(gt, rng, scale=s)
    f = tmp_path / "est.tum"
    write_tum(f, gt.t, p, q)
    res = tev.evaluate_run(str(f), str(V1_01_GT))
    # aligning the estimate onto the ground truth scales it by 1/s; the noise shrinks with it
    assert res["scale"] == pytest.approx(1.0 / s, rel=1e-3)
    assert res["ate_sim3"]["rmse"] == pytest.approx(SIGMA * np.sqrt(3) / s, rel=0.04)
    # a 25 % scale error over a ~8 m wide flight is tens of centimetres under SE(3)
    assert res["ate_se3"]["rmse"] > 0.2


def test_rpe_matches_the_noise_model(gt, tmp_path):
    rng = np.random.default_rng(3)
    theta = 0.5  # deg of rotation noise per pose, random axis
    p, q = moved(gt, rng, rot_noise_deg=theta)
    f = tmp_path / "est.csv"
    write_vins_csv(f, gt.t, p, q)
    res = tev.evaluate_run(str(f), str(V1_01_GT), segments=(1.0, 5.0))
    assert set(res["rpe"]) == {"1", "5"}
    for seg, r in res["rpe"].items():
        # relative rotation error of two independent perturbations of angle theta about uniform
        # axes: |theta u - theta v|, whose mean is theta * E|u - v| = 4/3 theta
        assert r["rot_mean"] == pytest.approx(4.0 / 3.0 * theta, rel=0.05), seg
        # translation: n_j - n_i (std sigma*sqrt(2) per axis, mean norm 2*sqrt(2/pi) of that), plus
        # the rotation noise of pose i acting on the segment: ~ |theta| * length, across the segment
        d = float(seg)
        lo = SIGMA * np.sqrt(2) * 2 * np.sqrt(2 / np.pi)
        hi = np.sqrt(lo ** 2 + (np.deg2rad(theta) * d) ** 2) * 1.15
        assert lo * 0.95 < r["trans_mean"] < hi, (seg, r["trans_mean"], lo, hi)
        assert r["pairs"] > 1000
    assert res["rpe"]["5"]["trans_mean"] > res["rpe"]["1"]["trans_mean"]


def test_rpe_translation_without_rotation_noise(gt, tmp_path):
    rng = np.random.default_rng(4)
    p, q = moved(gt, rng)
    f = tmp_path / "est.csv"
    write_vins_csv(f, gt.t, p, q)
    res = tev.evaluate_run(str(f), str(V1_01_GT), segments=(1.0, 2.0))
    expect = SIGMA * np.sqrt(2) * 2 * np.sqrt(2 / np.pi)  # mean norm of a difference of two noises
    for r in res["rpe"].values():
        assert r["trans_mean"] == pytest.approx(expect, rel=0.05)
        assert r["rot_mean"] < 0.01


def test_ground_truth_gap_is_not_bridged(gt, tmp_path):
    keep = (gt.t < gt.t[0] + 50) | (gt.t > gt.t[0] + 52)  # 2 s without ground truth
    g = tmp_path / "gt.tum"
    write_tum(g, gt.t[keep], gt.p[keep], gt.q_wxyz[keep])
    # estimate = ground truth at times half-way between its samples
    tq = 0.5 * (gt.t[:-1] + gt.t[1:])
    mask, (p, q) = tm.interpolate(gt.t, [gt.p, gt.q_wxyz], tq, 0.2, quat_index=1)
    assert mask.all()
    f = tmp_path / "est.csv"
    write_vins_csv(f, tq, p, q)
    res = tev.evaluate_run(str(f), str(g))
    kept = gt.t[keep]
    before, after = kept[kept < gt.t[0] + 50][-1], kept[kept > gt.t[0] + 52][0]
    inside_gap = np.sum((tq > before) & (tq < after))
    assert inside_gap > 30
    assert res["matched"] == len(tq) - inside_gap
    assert res["ate_se3"]["rmse"] < 1e-4  # only the csv's 5 decimals and interpolation


def test_td_error_against_a_known_offset():
    t = 100.0 + np.arange(200) * 0.05
    truth = {"stamp_s": t, "td_s": np.full(200, 0.060)}
    est = 0.060 + np.where(t < 105.0, 0.02, 0.001)  # 20 ms off until converged, then 1 ms
    res = tm.td_errors({"stamp_s": t, "td_s": est}, truth, settle_s=5.0)
    assert res["rmse_ms"] == pytest.approx(1.0, abs=1e-6)
    assert res["mean_ms"] == pytest.approx(61.0, abs=1e-6)
    const = tm.td_errors({"stamp_s": t, "td_s": est}, 0.060, settle_s=5.0)
    assert const["rmse_ms"] == pytest.approx(1.0, abs=1e-6)
