"""Camera-IMU time offset profiles td(t) (seconds).

Recorded image stamp = true capture time - td(t): an estimator following the
VINS-Mono convention (image clock + td = IMU clock) should find +td.
"""
import numpy as np

TD_LIMIT = 0.2
PROFILES = ("constant", "linear", "sinusoid", "random_walk")


def td_per_frame(cfg, t_rel, rng):
    """td for frames at relative true times t_rel (seconds since the first frame).
    cfg keys: profile, value, rate, mean, amplitude, period, phase, sigma, jitter."""
    profile = cfg.get("profile", "constant")
    t_rel = np.asarray(t_rel, float)
    if profile == "constant":
        td = np.full(len(t_rel), float(cfg.get("value", 0.0)))
    elif profile == "linear":
        td = float(cfg.get("value", 0.0)) + float(cfg.get("rate", 0.0)) * t_rel
    elif profile == "sinusoid":
        td = float(cfg.get("mean", 0.0)) + float(cfg.get("amplitude", 0.0)) * np.sin(
            2 * np.pi * t_rel / float(cfg.get("period", 12.0)) + float(cfg.get("phase", 0.0)))
    elif profile == "random_walk":
        # sigma in s/sqrt(s); reflected at the +-200 ms limit
        steps = rng.standard_normal(len(t_rel)) * float(cfg.get("sigma", 0.002))
        steps[0] = 0.0
        steps[1:] *= np.sqrt(np.diff(t_rel))
        td = float(cfg.get("value", 0.0)) + np.cumsum(steps)
        for _ in range(4):
            td = np.where(td > TD_LIMIT, 2 * TD_LIMIT - td, td)
            td = np.where(td < -TD_LIMIT, -2 * TD_LIMIT - td, td)
    else:
        raise ValueError("unknown td profile '%s' (one of %s)" % (profile, ", ".join(PROFILES)))
    jitter = float(cfg.get("jitter", 0.0))
    if jitter > 0:
        td = td + rng.standard_normal(len(t_rel)) * jitter
    if np.any(np.abs(td) > TD_LIMIT + 1e-12):
        raise ValueError("td profile reaches %.3f s; |td| must stay within %.1f s"
                         % (np.abs(td).max(), TD_LIMIT))
    return td
