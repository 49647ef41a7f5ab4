"""Scenario files (YAML): defaults, validation with errors that name the file
and the key."""
import copy
from pathlib import Path

import numpy as np
import yaml

from .imu import (CONSUMER_BIAS_ACC_RANGE, CONSUMER_BIAS_GYRO_RANGE, DEFAULT_BIAS_ACC,
                  DEFAULT_BIAS_GYRO, GRAVITY)
from .timeoffset import PROFILES

NUM = (int, float)
VEC3 = "vec3"
OPT_NUM = "optional number"
OPT_INT = "optional integer"
OPT_VEC3 = "optional vec3"
OPT_STR = "optional string"
BIAS = "bias"                   # a list of 3 numbers, or "random"
RANGE = "range"                 # [low, high] with low <= high
MAX_OBJECTS = 41                # 6 room faces + 6 per box within the renderer's 255 faces


class NumList:
    """A list of `n` numbers (None allowed when optional)."""

    def __init__(self, n, optional=False):
        self.n, self.optional = n, optional


# key -> (default, type)
SCHEMA = {
    "name": (None, OPT_STR),
    "description": ("", str),
    "trajectory": {
        "type": ("euroc", ("euroc", "synthetic", "handheld")),
        "sequence": (None, OPT_STR),          # euroc: file stem in euroc_gt
        "start": (0.0, NUM),                  # euroc: s after the first GT sample
        "duration": (None, OPT_NUM),          # s; euroc default: to the end
        "knot_dt": (None, OPT_NUM),           # spline knot spacing, s
        "speed": (1.0, NUM),                  # synthetic: RMS speed, m/s
        "rotation_rate": (1.0, NUM),          # synthetic: RMS rotation rate, rad/s
        "center": ([0.0, 0.0, 1.3], VEC3),    # synthetic, handheld (x, y)
        "extent": ([2.5, 2.5, 0.6], VEC3),    # synthetic: half sizes, m
        "walk_area": ([1.8, 1.4], NumList(2)),      # handheld: half sizes of the floor area, m
        "height": ([1.2, 1.6], RANGE),              # handheld: body height above the floor, m
        "walk_speed": ([0.3, 0.65], RANGE),         # handheld: cruising speed of a walk, m/s
        "turn_rate": ([0.12, 0.25], RANGE),         # handheld: yaw rate of turns and pans, rad/s
        "pause": ([1.0, 3.0], RANGE),               # handheld: standing still, s
        "initial_still": ([1.0, 2.0], RANGE),       # handheld: still after the first image, s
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
        "room_texture": ("mixed", ("mixed", "plain")),  # plain: painted walls and ceiling
        "posters": (0, int),                  # photographs hung on the walls
    },
    "camera": {
        "model": ("euroc_cam0", ("euroc_cam0", "pinhole")),
        "width": (None, OPT_INT),             # pinhole: pixels
        "height": (None, OPT_INT),
        "fx": (None, OPT_NUM),                # pinhole: px
        "fy": (None, OPT_NUM),
        "cx": (None, OPT_NUM),
        "cy": (None, OPT_NUM),
        "distortion": ([0.0, 0.0, 0.0, 0.0], NumList(4)),   # pinhole: radtan k1 k2 p1 p2
        "T_b_c": (None, NumList(16, optional=True)),        # pinhole: camera to body, row major
        "rate_hz": (20.0, NUM),
        "interval_jitter": (0.0, NUM),        # frame intervals uniform in 1/rate +- this, s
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
        "source": ("simulated", ("simulated", "recorded")),   # recorded: euroc only
        "rate_hz": (200.0, NUM),
        "noise": (True, bool),
        "noise_model": ("euroc", ("euroc", "custom")),
        "acc_n": (None, OPT_NUM),             # custom, VINS-Mono meaning (README Conventions)
        "gyr_n": (None, OPT_NUM),
        "acc_w": (None, OPT_NUM),
        "gyr_w": (None, OPT_NUM),
        "noise_scale": (1.0, NUM),
        "bias_gyro": (list(DEFAULT_BIAS_GYRO), BIAS),
        "bias_acc": (list(DEFAULT_BIAS_ACC), BIAS),
        "bias_gyro_range": (list(CONSUMER_BIAS_GYRO_RANGE), RANGE),   # random: |b| per axis
        "bias_acc_range": (list(CONSUMER_BIAS_ACC_RANGE), RANGE),
        "gravity": (GRAVITY, NUM),
        "duplicate_fraction": (0.0, NUM),     # bag only: readings written twice
        "reorder_fraction": (0.0, NUM),       # bag only: neighbours swapped (pairs per reading)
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
    "vins": {                                 # what vins_config.yaml tells the estimator
        "max_cnt": (150, int),
        "min_dist": (30, int),
        "freq": (10, int),
        "F_threshold": (1.0, NUM),
        "estimate_td": (1, int),
        "td": (0.0, NUM),                     # prior guess of the offset
        "acc_n": (None, OPT_NUM),             # default: the simulated IMU's values
        "gyr_n": (None, OPT_NUM),
        "acc_w": (None, OPT_NUM),
        "gyr_w": (None, OPT_NUM),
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
    def numbers(n, expect):
        if (not isinstance(value, list) or len(value) != n
                or not all(isinstance(v, NUM) and not isinstance(v, bool) for v in value)):
            bad(expect)
        return [float(v) for v in value]
    if kind in (VEC3, OPT_VEC3):
        if value is None and kind == OPT_VEC3:
            return None
        return numbers(3, "a list of 3 numbers")
    if isinstance(kind, NumList):
        if value is None and kind.optional:
            return None
        return numbers(kind.n, "a list of %d numbers" % kind.n)
    if kind == RANGE:
        lo_hi = numbers(2, "a list [low, high] of 2 numbers")
        if lo_hi[0] > lo_hi[1]:
            bad("[low, high] with low <= high")
        return lo_hi
    if kind == BIAS:
        if value == "random":
            return value
        return numbers(3, "a list of 3 numbers or 'random'")
    if kind == OPT_NUM:
        if value is None:
            return None
        kind = NUM
    if kind == OPT_INT:
        if value is None:
            return None
        kind = int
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
    if tr["type"] in ("synthetic", "handheld") and tr["duration"] is None:
        fail("trajectory.duration", "required for trajectory.type %s" % tr["type"])
    if tr["duration"] is not None and tr["duration"] <= 1.0:
        fail("trajectory.duration", "must be more than 1 s")
    if tr["knot_dt"] is not None and not 0.01 <= tr["knot_dt"] <= 0.5:
        fail("trajectory.knot_dt", "must be within [0.01, 0.5] s")
    if tr["type"] == "handheld":
        _check_handheld(tr, fail)
    scene = sc["scene"]
    for key in ("boxes", "pillars", "posters"):
        if scene[key] < 0:
            fail("scene." + key, "must not be negative")
    if scene["boxes"] + scene["pillars"] + scene["posters"] > MAX_OBJECTS:
        fail("scene.posters", "boxes + pillars + posters must stay within %d (the renderer's "
                              "255 faces)" % MAX_OBJECTS)
    cam = sc["camera"]
    if cam["shutter"] == "rolling" and not 0.0 < cam["readout_time"] < 1.0 / cam["rate_hz"]:
        fail("camera.readout_time", "rolling shutter needs 0 < readout_time < frame period")
    if cam["shutter"] == "global" and cam["readout_time"] != 0.0:
        fail("camera.readout_time", "must be 0 for a global shutter")
    if not 0.05 <= cam["scale"] <= 1.0:
        fail("camera.scale", "must be within [0.05, 1]")
    if cam["rate_hz"] <= 0:
        fail("camera.rate_hz", "must be positive")
    # jitter beyond half a period could make two frames' capture times meet
    if not 0.0 <= cam["interval_jitter"] < 0.5 / cam["rate_hz"]:
        fail("camera.interval_jitter", "must be within [0, half the frame period)")
    _check_camera_model(cam, fail)
    imu = sc["imu"]
    if imu["rate_hz"] <= 0:
        fail("imu.rate_hz", "must be positive")
    if cam["motion_blur_samples"] < 1:
        fail("camera.motion_blur_samples", "must be >= 1")
    _check_imu(imu, fail)
    if imu["source"] == "recorded":
        if tr["type"] != "euroc":
            fail("imu.source", "recorded needs trajectory.type euroc (the IMU of that flight)")
        if imu["noise_model"] != "euroc":
            fail("imu.noise_model", "the recorded IMU brings its own noise; leave it at euroc")
        if imu["rate_hz"] != 200.0:
            fail("imu.rate_hz", "the recorded EuRoC IMU runs at 200 Hz")
        if cam["interval_jitter"] != 0.0:
            fail("camera.interval_jitter", "the recorded flight's cam0 stamps set the frame times")
    for key in ("value", "mean"):
        if abs(sc["td"][key]) > 0.2:
            fail("td." + key, "|td| must stay within 0.2 s")
    if sc["td"]["profile"] == "sinusoid" and sc["td"]["period"] <= 0:
        fail("td.period", "must be positive")
    vins = sc["vins"]
    if vins["max_cnt"] <= 0:
        fail("vins.max_cnt", "must be positive")
    if vins["min_dist"] < 0:
        fail("vins.min_dist", "must not be negative")
    if vins["freq"] < 0:
        fail("vins.freq", "must not be negative")
    if vins["F_threshold"] <= 0:
        fail("vins.F_threshold", "must be positive")
    if vins["estimate_td"] not in (0, 1):
        fail("vins.estimate_td", "must be 0 or 1")
    if abs(vins["td"]) > 0.5:
        fail("vins.td", "the prior offset must stay within 0.5 s")
    for key in ("acc_n", "gyr_n", "acc_w", "gyr_w"):
        if vins[key] is not None and vins[key] < 0:
            fail("vins." + key, "must not be negative")
    return sc


def _check_handheld(tr, fail):
    if min(tr["walk_area"]) <= 0:
        fail("trajectory.walk_area", "half sizes must be positive")
    if tr["height"][0] < 0.3 or tr["height"][1] - tr["height"][0] < 0.1:
        fail("trajectory.height", "needs low >= 0.3 m and at least 0.1 m between low and high")
    if tr["walk_speed"][0] <= 0 or tr["walk_speed"][1] > 2.0:
        fail("trajectory.walk_speed", "must be within (0, 2] m/s")
    if tr["turn_rate"][0] <= 0 or tr["turn_rate"][1] > 2.0:
        fail("trajectory.turn_rate", "must be within (0, 2] rad/s")
    if tr["pause"][0] <= 0:
        fail("trajectory.pause", "must be positive")
    if tr["initial_still"][0] < 0:
        fail("trajectory.initial_still", "must not be negative")


def _check_camera_model(cam, fail):
    keys = ("width", "height", "fx", "fy", "cx", "cy", "T_b_c")
    if cam["model"] == "euroc_cam0":
        for key in keys:
            if cam[key] is not None:
                fail("camera." + key, "only for camera.model pinhole (euroc_cam0 has its own)")
        if cam["distortion"] != [0.0, 0.0, 0.0, 0.0]:
            fail("camera.distortion", "only for camera.model pinhole (euroc_cam0 has its own)")
        return
    for key in keys:
        if cam[key] is None:
            fail("camera." + key, "required for camera.model pinhole")
    for key in ("width", "height"):
        if cam[key] < 8:
            fail("camera." + key, "must be at least 8 px")
    for key in ("fx", "fy"):
        if cam[key] <= 0:
            fail("camera." + key, "must be positive")
    T = np.array(cam["T_b_c"]).reshape(4, 4)
    R = T[:3, :3]
    if (np.abs(T[3] - [0, 0, 0, 1]).max() > 0 or np.abs(R.T @ R - np.eye(3)).max() > 1e-6
            or np.linalg.det(R) < 0):
        fail("camera.T_b_c", "must be a rigid transform (16 numbers, row major, rotation "
                             "orthonormal to 1e-6, last row 0 0 0 1)")
    if np.abs(T[:3, 3]).max() > 1.0:
        fail("camera.T_b_c", "camera more than 1 m from the IMU")


def _check_imu(imu, fail):
    noise_keys = ("acc_n", "gyr_n", "acc_w", "gyr_w")
    for key in noise_keys:
        given = imu[key] is not None
        if imu["noise_model"] == "custom" and not given:
            fail("imu." + key, "required for imu.noise_model custom")
        if imu["noise_model"] == "euroc" and given:
            fail("imu." + key, "only for imu.noise_model custom")
        if given and imu[key] < 0:
            fail("imu." + key, "must not be negative")
    for key in ("bias_gyro_range", "bias_acc_range"):
        if imu[key][0] < 0:
            fail("imu." + key, "magnitudes must not be negative")
    if not 0.0 <= imu["duplicate_fraction"] <= 0.2:
        fail("imu.duplicate_fraction", "must be within [0, 0.2]")
    if not 0.0 <= imu["reorder_fraction"] <= 0.1:
        fail("imu.reorder_fraction", "must be within [0, 0.1]")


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
