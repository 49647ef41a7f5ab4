"""Scenario files (YAML): defaults, validation with errors that name the file
and the key."""
import copy
from pathlib import Path

import yaml

from .imu import DEFAULT_BIAS_ACC, DEFAULT_BIAS_GYRO, GRAVITY
from .timeoffset import PROFILES

NUM = (int, float)
VEC3 = "vec3"
OPT_NUM = "optional number"
OPT_VEC3 = "optional vec3"
OPT_STR = "optional string"

# key -> (default, type)
SCHEMA = {
    "name": (None, OPT_STR),
    "description": ("", str),
    "trajectory": {
        "type": ("euroc", ("euroc", "synthetic")),
        "sequence": (None, OPT_STR),          # euroc: file stem in euroc_gt
        "start": (0.0, NUM),                  # euroc: s after the first GT sample
        "duration": (None, OPT_NUM),          # s; euroc default: to the end
        "knot_dt": (None, OPT_NUM),           # spline knot spacing, s
        "speed": (1.0, NUM),                  # synthetic: RMS speed, m/s
        "rotation_rate": (1.0, NUM),          # synthetic: RMS rotation rate, rad/s
        "center": ([0.0, 0.0, 1.3], VEC3),    # synthetic
        "extent": ([2.5, 2.5, 0.6], VEC3),    # synthetic: half sizes, m
    },
    "scene": {
        "size": (None, OPT_VEC3),             # room size, m; default: from trajectory
        "center": (None, OPT_VEC3),
        "min_size": ([8.0, 8.0, 4.0], VEC3),
        "margin": (1.5, NUM),
        "boxes": (10, int),
        "pillars": (3, int),
        "weak_texture_fraction": (0.15, NUM),
        "texture_tile_m": (1.6, NUM),
        "clearance": (0.8, NUM),              # obstacle-free distance around the path, m
        "lighting_variation": (0.2, NUM),     # largest relative illumination change (+-)
    },
    "camera": {
        "rate_hz": (20.0, NUM),
        "shutter": ("global", ("global", "rolling")),
        "readout_time": (0.0, NUM),           # rolling: first to last row, s
        "read_noise": (1.5, NUM),             # grey levels (std)
        "shot_noise": (0.35, NUM),            # variance gain: var += shot_noise * level
        "gain": (1.2, NUM),
        "vignetting": (0.25, NUM),            # brightness loss at the corners
        "blur_sigma": (0.5, NUM),             # optics PSF, px
        "exposure_variation": (0.0, NUM),     # relative brightness changes (auto exposure)
        "exposure_period": (10.0, NUM),
        "motion_blur_time": (0.0, NUM),       # exposure time for motion blur, s (0: off)
        "motion_blur_samples": (3, int),
        "scale": (1.0, NUM),                  # <1: smaller sensor, same optics (tests)
    },
    "imu": {
        "rate_hz": (200.0, NUM),
        "noise": (True, bool),
        "noise_scale": (1.0, NUM),
        "bias_gyro": (list(DEFAULT_BIAS_GYRO), VEC3),
        "bias_acc": (list(DEFAULT_BIAS_ACC), VEC3),
        "gravity": (GRAVITY, NUM),
    },
    "td": {
        "profile": ("constant", PROFILES),
        "value": (0.0, NUM),                  # constant / linear start / random walk start
        "rate": (0.0, NUM),                   # linear: s per s
        "mean": (0.0, NUM),                   # sinusoid
        "amplitude": (0.0, NUM),
        "period": (12.0, NUM),
        "phase": (0.0, NUM),
        "sigma": (0.002, NUM),                # random walk, s/sqrt(s)
        "jitter": (0.0, NUM),                 # per-frame white jitter std, s
    },
}


class ScenarioError(ValueError):
    pass


def _check(value, kind, where):
    def bad(expect):
        raise ScenarioError("%s: expected %s, got %r" % (where, expect, value))
    if isinstance(kind, tuple) and all(isinstance(k, str) for k in kind):
        if value not in kind:
            bad("one of %s" % ", ".join(kind))
        return value
    if kind in (VEC3, OPT_VEC3):
        if value is None and kind == OPT_VEC3:
            return None
        if (not isinstance(value, list) or len(value) != 3
                or not all(isinstance(v, NUM) and not isinstance(v, bool) for v in value)):
            bad("a list of 3 numbers")
        return [float(v) for v in value]
    if kind == OPT_NUM:
        if value is None:
            return None
        kind = NUM
    if kind == OPT_STR:
        if value is None:
            return None
        kind = str
    if kind is bool:
        if not isinstance(value, bool):
            bad("true or false")
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            bad("an integer")
        return value
    if kind == NUM:
        if isinstance(value, bool) or not isinstance(value, NUM):
            bad("a number")
        return float(value)
    if not isinstance(value, kind):
        bad(kind.__name__)
    return value


def _merge(schema, data, where):
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ScenarioError("%s: expected a mapping, got %r" % (where, data))
    unknown = sorted(set(data) - set(schema))
    if unknown:
        raise ScenarioError("%s: unknown key '%s' (known: %s)"
                            % (where, unknown[0], ", ".join(sorted(schema))))
    out = {}
    for key, spec in schema.items():
        sub = "%s.%s" % (where, key) if where else key
        if isinstance(spec, dict):
            out[key] = _merge(spec, data.get(key), sub)
        else:
            default, kind = spec
            out[key] = _check(data[key], kind, sub) if key in data else copy.deepcopy(default)
    return out


def validate(data, source="<scenario>"):
    """Full scenario dict with defaults filled in; raises ScenarioError naming
    `source` and the offending key."""
    try:
        sc = _merge(SCHEMA, data, "")
    except ScenarioError as e:
        raise ScenarioError("%s: %s" % (source, e)) from None

    def fail(key, msg):
        raise ScenarioError("%s: %s: %s" % (source, key, msg))

    tr = sc["trajectory"]
    if tr["type"] == "euroc" and not tr["sequence"]:
        fail("trajectory.sequence", "required for trajectory.type euroc (e.g. V1_01_easy)")
    if tr["type"] == "synthetic" and tr["duration"] is None:
        fail("trajectory.duration", "required for trajectory.type synthetic")
    if tr["duration"] is not None and tr["duration"] <= 1.0:
        fail("trajectory.duration", "must be more than 1 s")
    if tr["knot_dt"] is not None and not 0.01 <= tr["knot_dt"] <= 0.5:
        fail("trajectory.knot_dt", "must be within [0.01, 0.5] s")
    cam = sc["camera"]
    if cam["shutter"] == "rolling" and not 0.0 < cam["readout_time"] < 1.0 / cam["rate_hz"]:
        fail("camera.readout_time", "rolling shutter needs 0 < readout_time < frame period")
    if cam["shutter"] == "global" and cam["readout_time"] != 0.0:
        fail("camera.readout_time", "must be 0 for a global shutter")
    if not 0.05 <= cam["scale"] <= 1.0:
        fail("camera.scale", "must be within [0.05, 1]")
    if cam["rate_hz"] <= 0:
        fail("camera.rate_hz", "must be positive")
    if sc["imu"]["rate_hz"] <= 0:
        fail("imu.rate_hz", "must be positive")
    if cam["motion_blur_samples"] < 1:
        fail("camera.motion_blur_samples", "must be >= 1")
    for key in ("value", "mean"):
        if abs(sc["td"][key]) > 0.2:
            fail("td." + key, "|td| must stay within 0.2 s")
    if sc["td"]["profile"] == "sinusoid" and sc["td"]["period"] <= 0:
        fail("td.period", "must be positive")
    return sc


def load(path):
    path = Path(path)
    try:
        with open(path) as f:
            data = yaml.safe_load(f)
    except FileNotFoundError:
        raise ScenarioError("%s: scenario file not found" % path) from None
    except yaml.YAMLError as e:
        raise ScenarioError("%s: not valid YAML: %s" % (path, e)) from None
    sc = validate(data, str(path))
    if sc["name"] is None:
        sc["name"] = path.stem
    return sc
