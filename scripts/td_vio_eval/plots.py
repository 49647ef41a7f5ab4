"""PNG plots of one evaluated run (matplotlib, no display needed)."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

_AXES = {"x": 0, "y": 1, "z": 2}


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def top_view(path, gt_evo, est_aligned, title, plane="xy", extra=None):
    """Estimate (SE(3)-aligned) over the ground truth, projected on `plane` ('auto': the two axes
    of widest ground-truth spread, for frames whose z is not up, e.g. a calibration target's).
    `extra`: list of (label, aligned trajectory) drawn too (e.g. a baseline)."""
    if plane == "auto":
        keep = sorted(np.argsort(np.std(gt_evo.positions_xyz, axis=0))[1:])
        plane = "xyz"[keep[0]] + "xyz"[keep[1]]
    a, b = _AXES[plane[0]], _AXES[plane[1]]
    fig, ax = plt.subplots(figsize=(6, 6))
    g = gt_evo.positions_xyz
    ax.plot(g[:, a], g[:, b], "k-", lw=1.2, label="ground truth")
    e = est_aligned.positions_xyz
    ax.plot(e[:, a], e[:, b], "-", color="tab:blue", lw=1.0, label="estimate")
    for label, tr in extra or []:
        p = tr.positions_xyz
        ax.plot(p[:, a], p[:, b], "-", lw=0.9, label=label)
    ax.plot(g[0, a], g[0, b], "ko", ms=5)
    ax.set_xlabel(f"{plane[0]} [m]")
    ax.set_ylabel(f"{plane[1]} [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{title} ({plane[0]}-{plane[1]})", fontsize=9)
    return _save(fig, path)


def td_over_time(path, td, title):
    """td_k estimate against the true td (ms) over time since the first estimated frame."""
    t0 = td["t"][0]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(td["t"] - t0, 1e3 * td["true"], "k--", lw=1.2, label="true td")
    ax.plot(td["t"] - t0, 1e3 * td["est"], "-", color="tab:red", lw=1.0, label="estimate td_k")
    ax.axvline(td["settle_s"], color="0.6", lw=0.8, ls=":")
    ax.set_xlabel("time since first estimate [s]")
    ax.set_ylabel("td [ms]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{title}  (RMS error after {td['settle_s']:g} s: {td['rmse_ms']:.2f} ms)", fontsize=9)
    return _save(fig, path)


def biases_over_time(path, td_bias, title, gt=None):
    """Gyroscope and accelerometer bias estimates (the paper's convergence figure); the true
    biases dashed when the ground truth has them (simulator's EuRoC csv)."""
    t = td_bias["stamp_s"]
    t0 = t[0]
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    colors = ["tab:red", "tab:green", "tab:blue"]
    for ax, key, unit, gtb in ((axes[0], "bg", "rad/s", None if gt is None else gt.bg),
                               (axes[1], "ba", "m/s^2", None if gt is None else gt.ba)):
        for i, c in enumerate("xyz"):
            ax.plot(t - t0, td_bias[f"{key}{c}"], "-", color=colors[i], lw=1.0, label=f"{key} {c}")
            if gtb is not None:
                sel = (gt.t >= t[0]) & (gt.t <= t[-1])
                ax.plot(gt.t[sel] - t0, gtb[sel, i], "--", color=colors[i], lw=0.9)
        ax.set_ylabel(f"{'gyroscope' if key == 'bg' else 'accelerometer'} bias [{unit}]")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=7, ncol=3)
    axes[1].set_xlabel("time since first estimate [s]" + ("  (dashed: true)" if gt is not None and gt.bg is not None else ""))
    axes[0].set_title(title, fontsize=9)
    return _save(fig, path)


def error_over_time(path, t, trans_err, rot_err, title):
    """Translation and rotation error of each pose after SE(3) alignment."""
    t = np.asarray(t)
    fig, axes = plt.subplots(2, 1, figsize=(7, 4.5), sharex=True)
    axes[0].plot(t - t[0], trans_err, "-", color="tab:blue", lw=1.0)
    axes[0].set_ylabel("translation error [m]")
    axes[1].plot(t - t[0], rot_err, "-", color="tab:orange", lw=1.0)
    axes[1].set_ylabel("rotation error [deg]")
    axes[1].set_xlabel("time since first estimate [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title(title + "  (SE(3)-aligned)", fontsize=9)
    return _save(fig, path)
