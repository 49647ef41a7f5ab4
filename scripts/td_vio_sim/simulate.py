"""td_vio simulator: scenario + seed -> bag, ASL folder, ground truth, td."""
import argparse
import os
import resource
import sys
import time

import numpy as np
import yaml

from . import scenario as scenario_mod
from . import trajectory as traj_mod
from .camera import load_euroc_cam0
from .imu import add_noise, euroc_imu_noise, ideal_imu
from .render import Renderer, row_times
from .scene import build_scene
from .sensor import Sensor
from .timeoffset import TD_LIMIT, td_per_frame
from . import writers

# Images start and end this far inside the IMU stream, so that stamps shifted by
# any |td| <= 0.2 s still have IMU data around them.
TD_MARGIN = 0.25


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
        return traj_mod.from_euroc(tr["sequence"], tr["start"] - TD_MARGIN, duration, knot)
    return traj_mod.synthetic(seed, tr["duration"] + extra, tr["speed"], tr["rotation_rate"],
                              tr["center"], tr["extent"], tr["knot_dt"] or 0.05)


class Simulation:
    """Everything but the frame loop: trajectory, IMU, frame times, td, scene."""

    def __init__(self, sc, seed=0, duration=None, textures=None):
        if duration is not None:
            sc = dict(sc, trajectory=dict(sc["trajectory"], duration=float(duration)))
        self.sc = sc
        self.seed = int(seed)
        ss = np.random.SeedSequence(self.seed)
        rng_traj, rng_scene, rng_imu, rng_td, rng_img = [np.random.default_rng(s) for s in ss.spawn(5)]
        cs = sc["camera"]
        self.rolling = cs["shutter"] == "rolling"
        self.readout = cs["readout_time"] if self.rolling else 0.0
        self.traj = make_trajectory(sc, int(rng_traj.integers(2 ** 31)), self.readout)
        cam = load_euroc_cam0()
        cam.rate_hz = sc["camera"]["rate_hz"]
        if sc["camera"]["scale"] < 1.0:
            cam = cam.scaled(sc["camera"]["scale"])
        self.camera = cam
        T = self.traj
        t0_ns = T.t_ref_ns + int(round(T.t_begin * 1e9))
        self.t0_ns = t0_ns

        # IMU: true times on a grid from the window start
        imu_dt_ns = int(round(1e9 / sc["imu"]["rate_hz"]))
        n_imu = int(np.floor(T.duration * 1e9 / imu_dt_ns)) + 1
        self.imu_ns = t0_ns + imu_dt_ns * np.arange(n_imu, dtype=np.int64)
        self.imu_t = self.rel(self.imu_ns)
        gyro, acc, kin = ideal_imu(T, self.imu_t, sc["imu"]["gravity"])
        self.gyro_true, self.acc_true, self.kin = gyro, acc, kin
        noise = euroc_imu_noise()
        noise = {k: v * sc["imu"]["noise_scale"] for k, v in noise.items() if k != "rate_hz"}
        self.imu_noise = noise
        self.gyro, self.acc, self.bias_gyro, self.bias_acc = add_noise(
            rng_imu, gyro, acc, imu_dt_ns * 1e-9, noise, sc["imu"]["bias_gyro"],
            sc["imu"]["bias_acc"], enabled=sc["imu"]["noise"])

        # frames: first-row capture times on the camera grid, TD_MARGIN after the
        # first IMU sample; `duration` s of images (60 s at 20 Hz: 1200 frames)
        cam_dt_ns = int(round(1e9 / cs["rate_hz"]))
        first = t0_ns + int(round(TD_MARGIN * 1e9))
        last_allowed = self.imu_ns[-1] - int(round((TD_MARGIN + self.readout) * 1e9))
        n_frames = int(np.floor((T.duration - 2 * TD_MARGIN - self.readout) * cs["rate_hz"] + 1e-6))
        n_frames = min(n_frames, (last_allowed - first) // cam_dt_ns + 1)
        if n_frames < 1:
            raise ValueError("trajectory window too short for any frame")
        self.frame_ns = first + cam_dt_ns * np.arange(n_frames, dtype=np.int64)
        self.frame_t = self.rel(self.frame_ns)
        self.mid_ns = self.frame_ns + int(round(self.row_offset(cam.height // 2) * 1e9))
        self.td = td_per_frame(sc["td"], self.frame_t - self.frame_t[0], rng_td)
        self.stamp_ns = self.frame_ns - np.round(self.td * 1e9).astype(np.int64)
        if np.any(np.diff(self.stamp_ns) <= 0):
            raise ValueError("td profile makes image stamps non-increasing")

        # scene sized to where the camera goes
        ts = np.arange(T.t_begin, T.t_end, 0.05)
        _, p_w_b = T.pose(ts)
        self.scene = build_scene(rng_scene, p_w_b, sc["scene"], textures=textures)
        self.renderer = None
        self.sensor = Sensor(cam, cs, rng_img)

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


def run(sc, seed, out_dir, duration=None, write_bag=True, write_asl=True, progress=True,
        textures=None):
    t_start = time.time()
    sim = Simulation(sc, seed, duration, textures)
    os.makedirs(out_dir, exist_ok=True)
    cam = sim.camera
    n = len(sim.frame_ns)
    log = (lambda *a: print(*a, flush=True)) if progress else (lambda *a: None)
    log("td_vio_simulate: %s seed %d: %s, %d frames %dx%d (%.1f s) %s shutter%s, %d IMU samples"
        % (sc["name"], seed, sim.traj.name, n, cam.width, cam.height, n / cam.rate_hz,
           "rolling" if sim.rolling else "global",
           " (tr %.1f ms)" % (sim.readout * 1e3) if sim.rolling else "", len(sim.imu_ns)))

    # small outputs first (complete even if the frame loop is interrupted)
    k = sim.kin
    writers.write_tum(os.path.join(out_dir, "groundtruth.tum"), sim.imu_ns, k["p_w_b"], k["R_w_b"])
    writers.write_td_csv(os.path.join(out_dir, "td.csv"), sim.stamp_ns, sim.frame_ns,
                         sim.mid_ns, sim.td)
    writers.write_vins_yaml(os.path.join(out_dir, "vins_config.yaml"), cam, sim.rolling, sim.readout)
    with open(os.path.join(out_dir, "scenario.yaml"), "w") as f:
        f.write("# resolved td_vio scenario (all defaults filled in); seed %d\n" % seed)
        yaml.safe_dump(sim.sc, f, sort_keys=False)

    bag = asl = None
    t_render = 0.0
    try:
        if write_bag:
            bag = writers.BagWriter(os.path.join(out_dir, "sim.bag"))
            bag.set_imu(sim.imu_ns, sim.gyro, sim.acc)
        if write_asl:
            asl = writers.AslWriter(out_dir, cam)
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
    with open(os.path.join(out_dir, "info.yaml"), "w") as f:
        yaml.safe_dump(info, f, sort_keys=False)
    log("td_vio_simulate: %d frames in %.1f s: %.1f frames per second (render only %.1f fps), "
        "setup %.1f s, peak memory %.0f MB -> %s"
        % (n, el, fps, info["render_fps"] or 0, info["setup_s"], peak_mb, out_dir))
    return sim, info


def main(argv=None):
    ap = argparse.ArgumentParser(
        prog="td_vio_simulate",
        description="Render an EuRoC-like visual-inertial dataset (bag + ASL folder) "
                    "from a scenario file.")
    ap.add_argument("--scenario", required=True, help="scenario YAML, e.g. config/sim/v1_01_gs_td0.yaml")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--duration", type=float, default=None, help="override the trajectory length, s")
    ap.add_argument("--no-bag", action="store_true", help="do not write sim.bag")
    ap.add_argument("--no-asl", action="store_true", help="do not write the mav0 ASL folder")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    try:
        sc = scenario_mod.load(args.scenario)
        run(sc, args.seed, args.out, args.duration, not args.no_bag, not args.no_asl,
            progress=not args.quiet)
    except (scenario_mod.ScenarioError, ValueError, FileNotFoundError, KeyError) as e:
        print("td_vio_simulate: error: %s" % e, file=sys.stderr)
        return 2
    return 0
