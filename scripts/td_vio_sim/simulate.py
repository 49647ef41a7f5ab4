"""td_vio simulator: scenario + seed -> bag, ASL folder, ground truth, td."""
import argparse
import copy
import os
import resource
import sys
import time

import numpy as np
import yaml

from . import recorded
from . import scenario as scenario_mod
from . import trajectory as traj_mod
from .camera import from_scenario as camera_from_scenario
from .imu import add_noise, add_noise_vins, bag_order, euroc_imu_noise, ideal_imu, random_bias
from .render import Renderer, row_times
from .scene import build_scene
from .sensor import Sensor
from .timeoffset import TD_LIMIT, td_per_frame
from . import writers

# Images start and end this far inside the IMU stream, so that stamps shifted by
# any |td| <= 0.2 s still have IMU data around them.
TD_MARGIN = 0.25
NOISE_KEYS = ("acc_n", "gyr_n", "acc_w", "gyr_w")


def make_trajectory(sc, seed, readout_time=0.0):
    """Body trajectory covering the image span [start, start + duration] plus
    TD_MARGIN on both sides (and the last frame's readout) for the IMU."""
    tr = sc["trajectory"]
    extra = 2 * TD_MARGIN + readout_time
    if tr["type"] == "euroc":
        path = traj_mod.euroc_gt_file(tr["sequence"])
        knot = tr["knot_dt"]
        if knot is None:
            # 0.05 s follows EuRoC's flight dynamics; sparser ground truth (20 Hz)
            # needs at least two samples per knot
            with open(path) as f:
                t = [float(line.split()[0]) for line, _ in zip(
                    (l for l in f if l.strip() and not l.startswith("#")), range(200))]
            knot = max(0.05, 2.0 * float(np.median(np.diff(t))))
        duration = None if tr["duration"] is None else tr["duration"] + extra
        # the recorded IMU shows the real standstill wherever the window starts
        recorded_imu = sc.get("imu", {}).get("source") == "recorded"
        return traj_mod.from_euroc(tr["sequence"], tr["start"] - TD_MARGIN, duration, knot,
                                   hold_still_from_window=recorded_imu)
    if tr["type"] == "handheld":
        R_b_c = camera_from_scenario(sc["camera"]).T_b_c[:3, :3]
        return traj_mod.handheld(seed, tr["duration"] + extra, tr["center"], tr["walk_area"],
                                 tr["height"], tr["walk_speed"], tr["turn_rate"], tr["pause"],
                                 tr["initial_still"], t_first_image=TD_MARGIN, R_b_c=R_b_c,
                                 knot_dt=tr["knot_dt"] or 0.05)
    return traj_mod.synthetic(seed, tr["duration"] + extra, tr["speed"], tr["rotation_rate"],
                              tr["center"], tr["extent"], tr["knot_dt"] or 0.05)


def vins_noise(sc):
    """acc_n, gyr_n, acc_w, gyr_w for vins_config.yaml: the scenario's vins
    section, else what the simulated IMU really has (custom model), else
    VINS-Mono's EuRoC values."""
    ims, vins = sc["imu"], sc["vins"]
    base = (dict(writers.EUROC_VINS_NOISE) if ims["noise_model"] == "euroc"
            else {k: ims[k] for k in NOISE_KEYS})
    return {k: base[k] if vins[k] is None else vins[k] for k in NOISE_KEYS}


class Simulation:
    """Everything but the frame loop: trajectory, IMU, frame times, td, scene."""

    def __init__(self, sc, seed=0, duration=None, textures=None):
        if duration is not None:
            sc = dict(sc, trajectory=dict(sc["trajectory"], duration=float(duration)))
        self.sc = sc
        self.seed = int(seed)
        ss = np.random.SeedSequence(self.seed)
        rng_traj, rng_scene, rng_imu, rng_td, rng_img = [np.random.default_rng(s) for s in ss.spawn(5)]
        # streams of later features: spawned after the first five, which stay as they were
        rng_frames, rng_faults, rng_bias = [np.random.default_rng(s) for s in ss.spawn(3)]
        cs, ims = sc["camera"], sc["imu"]
        self.rolling = cs["shutter"] == "rolling"
        self.readout = cs["readout_time"] if self.rolling else 0.0
        self.traj = make_trajectory(sc, int(rng_traj.integers(2 ** 31)), self.readout)
        cam = camera_from_scenario(cs)
        self.camera = cam
        T = self.traj
        t0_ns = T.t_ref_ns + int(round(T.t_begin * 1e9))
        self.t0_ns = t0_ns
        self.recorded = ims["source"] == "recorded"
        self.gyro_check = None
        if self.recorded:
            self._recorded_imu(sc)
        else:
            self._simulated_imu(sc, rng_imu, rng_bias)

        # frames: first-row capture times TD_MARGIN after the first IMU sample;
        # `duration` s of images (60 s at 20 Hz: 1200 frames) on the camera grid,
        # with jittered intervals, or at the recorded flight's cam0 stamps
        cam_dt_ns = int(round(1e9 / cs["rate_hz"]))
        first = t0_ns + int(round(TD_MARGIN * 1e9))
        last_allowed = self.imu_ns[-1] - int(round((TD_MARGIN + self.readout) * 1e9))
        n_frames = int(np.floor((T.duration - 2 * TD_MARGIN - self.readout) * cs["rate_hz"] + 1e-6))
        if self.recorded:
            cam_ns = recorded.load_cam0_stamps(T.name)
            self.frame_ns = cam_ns[(cam_ns >= first) & (cam_ns <= last_allowed)][:n_frames]
        elif cs["interval_jitter"] > 0:
            j = cs["interval_jitter"]
            intervals = np.round((1.0 / cs["rate_hz"] + rng_frames.uniform(-j, j, max(n_frames - 1, 0)))
                                 * 1e9).astype(np.int64)
            frame_ns = first + np.concatenate([[0], np.cumsum(intervals)]).astype(np.int64)
            self.frame_ns = frame_ns[(frame_ns <= last_allowed)][:max(n_frames, 0)]
        else:
            n_frames = min(n_frames, (last_allowed - first) // cam_dt_ns + 1)
            self.frame_ns = first + cam_dt_ns * np.arange(max(n_frames, 0), dtype=np.int64)
        if len(self.frame_ns) < 1:
            raise ValueError("trajectory window too short for any frame")
        self.frame_t = self.rel(self.frame_ns)
        self.mid_ns = self.frame_ns + int(round(self.row_offset(cam.height // 2) * 1e9))
        self.td = td_per_frame(sc["td"], self.frame_t - self.frame_t[0], rng_td)
        self.stamp_ns = self.frame_ns - np.round(self.td * 1e9).astype(np.int64)
        if np.any(np.diff(self.stamp_ns) <= 0):
            raise ValueError("td profile makes image stamps non-increasing")
        # the order in which the IMU readings reach the bag (driver faults)
        self.bag_receive_ns, self.bag_index = bag_order(
            self.imu_ns, ims["duplicate_fraction"], ims["reorder_fraction"], rng_faults)
        self.first_motion_t = traj_mod.first_motion(T)

        # scene sized to where the camera goes
        ts = np.arange(T.t_begin, T.t_end, 0.05)
        _, p_w_b = T.pose(ts)
        self.scene = build_scene(rng_scene, p_w_b, sc["scene"], textures=textures)
        self.renderer = None
        self.sensor = Sensor(cam, cs, rng_img)

    def _simulated_imu(self, sc, rng_imu, rng_bias):
        """IMU at true times on a grid from the window start, from the spline."""
        T, ims = self.traj, sc["imu"]
        imu_dt_ns = int(round(1e9 / ims["rate_hz"]))
        n_imu = int(np.floor(T.duration * 1e9 / imu_dt_ns)) + 1
        self.imu_ns = self.t0_ns + imu_dt_ns * np.arange(n_imu, dtype=np.int64)
        self.imu_t = self.rel(self.imu_ns)
        gyro, acc, kin = ideal_imu(T, self.imu_t, ims["gravity"])
        self.gyro_true, self.acc_true, self.kin = gyro, acc, kin
        bias_gyro0, bias_acc0 = ims["bias_gyro"], ims["bias_acc"]
        if bias_gyro0 == "random":
            bias_gyro0 = random_bias(rng_bias, ims["bias_gyro_range"])
        if bias_acc0 == "random":
            bias_acc0 = random_bias(rng_bias, ims["bias_acc_range"])
        self.bias_gyro0, self.bias_acc0 = [float(b) for b in bias_gyro0], [float(b) for b in bias_acc0]
        if ims["noise_model"] == "euroc":
            noise = euroc_imu_noise()
            noise = {k: v * ims["noise_scale"] for k, v in noise.items() if k != "rate_hz"}
            self.imu_noise = noise
            self.gyro, self.acc, self.bias_gyro, self.bias_acc = add_noise(
                rng_imu, gyro, acc, imu_dt_ns * 1e-9, noise, bias_gyro0, bias_acc0,
                enabled=ims["noise"])
        else:
            noise = {k: ims[k] * ims["noise_scale"] for k in NOISE_KEYS}
            self.imu_noise = noise
            self.gyro, self.acc, self.bias_gyro, self.bias_acc = add_noise_vins(
                rng_imu, gyro, acc, imu_dt_ns * 1e-9, noise, bias_gyro0, bias_acc0,
                enabled=ims["noise"])

    def _recorded_imu(self, sc):
        """The flight's real IMU readings inside the window, checked against the
        spline's body rate; true biases from the ground truth when it has them."""
        T = self.traj
        sequence = T.name
        ns, gyro, acc = recorded.load_imu(sequence)
        t_end_ns = T.t_ref_ns + int(round(T.t_end * 1e9))
        sel = (ns >= self.t0_ns) & (ns <= t_end_ns)
        # a window the recording does not cover would silently lose IMU data
        if (not sel.any() or ns[sel][0] - self.t0_ns > 10_000_000
                or t_end_ns - ns[sel][-1] > 10_000_000):
            raise ValueError("recorded IMU of %s (%.2f .. %.2f s) does not cover the window "
                             "%.2f .. %.2f s" % (sequence, (ns[0] - T.t_ref_ns) * 1e-9,
                                                 (ns[-1] - T.t_ref_ns) * 1e-9, T.t_begin, T.t_end))
        self.imu_ns = ns[sel]
        self.imu_t = self.rel(self.imu_ns)
        self.gyro_true, self.acc_true, self.kin = ideal_imu(T, self.imu_t, sc["imu"]["gravity"])
        self.gyro, self.acc = gyro[sel], acc[sel]
        self.bias_gyro, self.bias_acc = recorded.gt_biases(sequence, self.imu_ns, T.t_ref_ns)
        self.bias_gyro0 = self.bias_gyro[0].tolist()
        self.bias_acc0 = self.bias_acc[0].tolist()
        self.imu_noise = None
        self.gyro_check = recorded.check_gyro(T, self.imu_ns, self.gyro, sequence)

    def rel(self, ns):
        return (np.asarray(ns, np.int64) - self.traj.t_ref_ns) * 1e-9

    def row_offset(self, row):
        """Capture time of `row` after the first row: r * tr / H."""
        return np.asarray(row, float) * (self.readout / self.camera.height)

    def camera_poses(self, t):
        """R_w_c, p_w_c at times t: T_w_c = T_w_b T_b_c."""
        R_w_b, p_w_b = self.traj.pose(t)
        T_b_c = self.camera.T_b_c
        return R_w_b @ T_b_c[:3, :3], p_w_b + R_w_b @ T_b_c[:3, 3]

    def frame_row_times(self, i):
        """True capture time (relative s) of every image row of frame i."""
        return row_times(self.frame_t[i], self.readout, self.camera.height)

    def radiance(self, i):
        if self.renderer is None:
            self.renderer = Renderer(self.camera, self.scene)
        cs = self.sc["camera"]
        rows = self.frame_row_times(i)
        if cs["motion_blur_time"] <= 0:
            return self.renderer.render(*self.camera_poses(rows))
        n = cs["motion_blur_samples"]
        acc = None
        # exposure centred on the capture time of each row
        for s in (np.arange(n) + 0.5) / n - 0.5:
            img = self.renderer.render(*self.camera_poses(rows + s * cs["motion_blur_time"]))
            acc = img if acc is None else acc + img
        return acc / np.float32(n)

    def image(self, i, noise=True):
        return self.sensor.expose(self.radiance(i), self.frame_t[i] - self.frame_t[0], noise)


def apply_overrides(sc, td=None, max_cnt=None, source="<scenario>"):
    """The scenario with the command line's constant offset `td` (replacing the
    td profile) and vins max_cnt, validated again."""
    if td is None and max_cnt is None:
        return sc
    data = copy.deepcopy(sc)
    if td is not None:
        data["td"] = {"profile": "constant", "value": float(td)}
    if max_cnt is not None:
        data["vins"]["max_cnt"] = int(max_cnt)
    return scenario_mod.validate(data, "%s (command line)" % source)


def motion_summary(sim):
    """Mean / max speed and rotation rate over the image span (5 ms grid)."""
    T = sim.traj
    t = np.arange(sim.frame_t[0], sim.frame_t[-1], 0.005)
    if len(t) < 2:
        t = np.array([sim.frame_t[0]])
    k = T.kinematics(t)
    v = np.linalg.norm(k["v_w"], axis=1)
    w = np.linalg.norm(k["omega_b"], axis=1)
    return dict(mean_speed=float(v.mean()), max_speed=float(v.max()),
                mean_rotation_rate=float(w.mean()), max_rotation_rate=float(w.max()))


def run(sc, seed, out_dir, duration=None, write_bag=True, write_asl=True, progress=True,
        textures=None, overrides=None):
    t_start = time.time()
    sim = Simulation(sc, seed, duration, textures)
    os.makedirs(out_dir, exist_ok=True)
    cam = sim.camera
    n = len(sim.frame_ns)
    log = (lambda *a: print(*a, flush=True)) if progress else (lambda *a: None)
    log("td_vio_simulate: %s seed %d: %s, %d frames %dx%d (%.1f s) %s shutter%s, %d IMU samples%s"
        % (sc["name"], seed, sim.traj.name, n, cam.width, cam.height, n / cam.rate_hz,
           "rolling" if sim.rolling else "global",
           " (tr %.1f ms)" % (sim.readout * 1e3) if sim.rolling else "", len(sim.imu_ns),
           " (recorded)" if sim.recorded else ""))
    if sim.gyro_check:
        log("  recorded gyro vs trajectory: best shift %+.2f ms, RMS %.3f rad/s, correlation %.3f"
            % (sim.gyro_check["shift_ms"], sim.gyro_check["rms"], sim.gyro_check["correlation"]))

    # small outputs first (complete even if the frame loop is interrupted)
    k = sim.kin
    writers.write_tum(os.path.join(out_dir, "groundtruth.tum"), sim.imu_ns, k["p_w_b"], k["R_w_b"])
    writers.write_td_csv(os.path.join(out_dir, "td.csv"), sim.stamp_ns, sim.frame_ns,
                         sim.mid_ns, sim.td)
    vins = dict(sim.sc["vins"], **vins_noise(sim.sc))
    writers.write_vins_yaml(os.path.join(out_dir, "vins_config.yaml"), cam, sim.rolling, sim.readout,
                            settings=vins)
    with open(os.path.join(out_dir, "scenario.yaml"), "w") as f:
        f.write("# resolved td_vio scenario (all defaults filled in); seed %d\n" % seed)
        if overrides:
            f.write("# command line: %s\n" % " ".join(
                "--%s %s" % (key.replace("_", "-"), value) for key, value in overrides.items()))
        yaml.safe_dump(sim.sc, f, sort_keys=False)

    bag = asl = None
    t_render = 0.0
    try:
        if write_bag:
            bag = writers.BagWriter(os.path.join(out_dir, "sim.bag"))
            bag.set_imu(sim.imu_ns, sim.gyro, sim.acc, sim.bag_receive_ns, sim.bag_index)
        if write_asl:
            # the ASL folder is the clean dataset: every reading once, in time
            # order (the driver faults are in the bag only)
            asl = writers.AslWriter(out_dir, cam, imu_sensor_yaml=writers.imu_sensor_yaml_text(
                sim.imu_noise, sim.sc["imu"]) if sim.sc["imu"]["noise_model"] == "custom" else None)
            asl.write_imu(sim.imu_ns, sim.gyro, sim.acc)
            asl.write_groundtruth(sim.imu_ns, k["p_w_b"], k["R_w_b"], k["v_w"],
                                  sim.bias_gyro, sim.bias_acc)
        t_loop = time.time()
        for i in range(n):
            t_a = time.time()
            img = sim.image(i)
            t_render += time.time() - t_a
            if bag:
                bag.write_image(int(sim.stamp_ns[i]), img)
            if asl:
                asl.write_image(int(sim.stamp_ns[i]), img)
            if progress and (i + 1) % 100 == 0:
                el = time.time() - t_loop
                log("  frame %d/%d  %.1f fps" % (i + 1, n, (i + 1) / el))
    finally:
        if bag:
            bag.close()
        if asl:
            asl.close()
    el = time.time() - t_loop
    fps = n / el if el > 0 else float("inf")
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    info = dict(name=sc["name"], seed=int(seed), frames=int(n), imu_samples=int(len(sim.imu_ns)),
                duration_s=float(n / cam.rate_hz), imu_duration_s=float(sim.traj.duration), fps=float(fps),
                render_fps=float(n / t_render) if t_render > 0 else None,
                setup_s=float(t_loop - t_start), total_s=float(time.time() - t_start),
                peak_rss_mb=float(peak_mb), td_min=float(sim.td.min()), td_max=float(sim.td.max()),
                rolling_shutter=bool(sim.rolling), readout_time=float(sim.readout),
                first_imu_ns=int(sim.imu_ns[0]), first_frame_ns=int(sim.frame_ns[0]))
    info.update(run_info(sim, overrides))
    with open(os.path.join(out_dir, "info.yaml"), "w") as f:
        yaml.safe_dump(info, f, sort_keys=False)
    log("td_vio_simulate: %d frames in %.1f s: %.1f frames per second (render only %.1f fps), "
        "setup %.1f s, peak memory %.0f MB -> %s"
        % (n, el, fps, info["render_fps"] or 0, info["setup_s"], peak_mb, out_dir))
    return sim, info


def run_info(sim, overrides=None):
    """info.yaml entries beyond the render statistics: first motion, sensors,
    faults, the recorded-IMU check and the command-line overrides."""
    T, sc = sim.traj, sim.sc
    info = {}
    if sim.first_motion_t is None:
        info.update(first_motion_s=None, first_motion_ns=None)
    else:
        info.update(first_motion_s=float(sim.first_motion_t - sim.frame_t[0]),
                    first_motion_ns=int(T.t_ref_ns + int(round(sim.first_motion_t * 1e9))))
    info.update(motion_summary(sim))
    intervals = np.diff(sim.frame_ns) * 1e-9
    cam = sim.camera
    info.update(trajectory_type=sc["trajectory"]["type"], imu_source=sc["imu"]["source"],
                imu_noise_model=sc["imu"]["noise_model"],
                bias_gyro0=[float(b) for b in sim.bias_gyro0],
                bias_acc0=[float(b) for b in sim.bias_acc0],
                bag_imu_messages=int(len(sim.bag_index)),
                imu_duplicates=int(len(sim.bag_index) - len(np.unique(sim.bag_index))),
                imu_reordered_pairs=int(np.sum(np.diff(sim.imu_ns[sim.bag_index]) < 0)),
                camera_model=sc["camera"]["model"], image_width=int(cam.width),
                image_height=int(cam.height),
                frame_interval_min_s=float(intervals.min()) if len(intervals) else None,
                frame_interval_max_s=float(intervals.max()) if len(intervals) else None,
                vins_max_cnt=int(sc["vins"]["max_cnt"]), vins_td=float(sc["vins"]["td"]),
                vins_estimate_td=int(sc["vins"]["estimate_td"]))
    if sim.gyro_check is not None:
        info.update(gyro_check_shift_ms=sim.gyro_check["shift_ms"],
                    gyro_check_rms=sim.gyro_check["rms"],
                    gyro_check_correlation=sim.gyro_check["correlation"])
    info["overrides"] = dict(overrides or {})
    return info


def main(argv=None):
    ap = argparse.ArgumentParser(
        prog="td_vio_simulate",
        description="Render an EuRoC-like visual-inertial dataset (bag + ASL folder) "
                    "from a scenario file.")
    ap.add_argument("--scenario", required=True, help="scenario YAML, e.g. config/sim/v1_01_gs_td0.yaml")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--duration", type=float, default=None, help="override the trajectory length, s")
    ap.add_argument("--td", type=float, default=None, metavar="SECONDS",
                    help="constant camera-IMU offset, replacing the scenario's td profile")
    ap.add_argument("--max-cnt", type=int, default=None, metavar="N",
                    help="max_cnt written into vins_config.yaml")
    ap.add_argument("--no-bag", action="store_true", help="do not write sim.bag")
    ap.add_argument("--no-asl", action="store_true", help="do not write the mav0 ASL folder")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    try:
        sc = scenario_mod.load(args.scenario)
        overrides = {key: value for key, value in (("td", args.td), ("max_cnt", args.max_cnt))
                     if value is not None}
        sc = apply_overrides(sc, args.td, args.max_cnt, args.scenario)
        run(sc, args.seed, args.out, args.duration, not args.no_bag, not args.no_asl,
            progress=not args.quiet, overrides=overrides)
    except (scenario_mod.ScenarioError, ValueError, FileNotFoundError, KeyError) as e:
        print("td_vio_simulate: error: %s" % e, file=sys.stderr)
        return 2
    return 0
