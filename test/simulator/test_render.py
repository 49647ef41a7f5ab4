"""Renderer geometry: projections of scene points land where the renderer drew
them (global shutter), and rolling-shutter rows are rendered at t0 + r tr / H."""
import cv2
import numpy as np
import pytest
from scipy.special import erf

from td_vio_sim import so3
from td_vio_sim.camera import load_euroc_cam0
from td_vio_sim.render import Renderer, row_times
from td_vio_sim.scene import TILE, simple_scene
from td_vio_sim.simulate import Simulation

ROOM_LO, ROOM_HI = (-4.0, -4.0, 0.0), (4.0, 4.0, 3.0)


def forward_camera(yaw, pitch=0.0):
    """R_w_c of a camera looking horizontally along yaw (x right, y down), pitched."""
    cy, sy = np.cos(yaw), np.sin(yaw)
    R = np.column_stack([[sy, -cy, 0.0], [0.0, 0.0, -1.0], [cy, sy, 0.0]])
    return R @ so3.exp(np.array([pitch, 0.0, 0.0]))


def checkerboard(squares=8):
    k = np.arange(TILE) * squares // TILE
    return (((k[:, None] + k[None, :]) % 2) * 0.6 + 0.2).astype(np.float32)


def test_cast_hit_points_project_back_to_their_pixels(short_scenario):
    """Every pixel's ray hit, projected with the forward camera model
    (T_w_c = T_w_b T_b_c, pinhole + radial-tangential), lands on that pixel."""
    sim = Simulation(short_scenario(), seed=1)
    cam = sim.camera
    rd = Renderer(cam, sim.scene)
    R_w_c, p_w_c = sim.camera_poses(sim.frame_row_times(5))
    t, face, r, c = rd.cast(R_w_c, p_w_c)
    P_w = np.stack([c[a] + t * r[a] for a in range(3)], axis=-1).reshape(-1, 3).astype(float)
    uv, front = cam.project((P_w - p_w_c[0]) @ R_w_c[0])
    v, u = np.mgrid[0:cam.height, 0:cam.width]
    err = np.hypot(uv[:, 0] - u.ravel(), uv[:, 1] - v.ravel())
    assert front.all()
    # float32 ray casting over a ~10 m room: errors ~1e-4 px; 0.01 px is far
    # below anything a tracker could notice
    assert err.max() < 0.01
    assert len(np.unique(face)) >= 4          # several faces really were hit


def test_global_shutter_checkerboard_corners_are_subpixel_exact():
    cam = load_euroc_cam0()
    tile_m = 1.6                               # 8 squares of 0.2 m per tile
    scene = simple_scene(ROOM_LO, ROOM_HI, [checkerboard(8)], tile_m=tile_m)
    rd = Renderer(cam, scene)
    R_w_c = forward_camera(np.radians(12.0), np.radians(-8.0))
    p_w_c = np.array([1.2, 0.3, 1.4])
    img = rd.render(R_w_c[None], p_w_c[None])
    # checker corners on the wall x = 4: y and z multiples of 0.2 m
    ys, zs = np.meshgrid(np.arange(-3.8, 3.81, 0.2), np.arange(0.2, 2.81, 0.2))
    P_w = np.column_stack([np.full(ys.size, 4.0), ys.ravel(), zs.ravel()])
    uv, front = cam.project((P_w - p_w_c) @ R_w_c)
    m = 12
    keep = front & (uv[:, 0] > m) & (uv[:, 0] < cam.width - m) & (uv[:, 1] > m) & (uv[:, 1] < cam.height - m)
    uv = uv[keep]
    assert len(uv) > 60
    # start the detector 0.6-0.7 px off, so that it must find the drawn corner
    init = (uv + np.array([0.7, -0.6])).astype(np.float32).reshape(-1, 1, 2)
    found = cv2.cornerSubPix((img * 255).astype(np.float32), init, (5, 5), (-1, -1),
                             (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 100, 1e-4))
    d = found.reshape(-1, 2) - uv
    err = np.linalg.norm(d, axis=1)
    # One ray per pixel leaves a small random jitter on sharp edges (measured
    # median 0.04 px, max 0.11 px); a systematic shift, as a half-pixel or
    # half-texel convention slip or a wrong distortion/extrinsic would cause,
    # shows in the mean, which must stay near zero (measured 0.001 px).
    assert np.abs(d.mean(axis=0)).max() < 0.02
    assert np.median(err) < 0.08
    assert err.max() < 0.2


def edge_texture(sigma=4.0):
    """Vertical soft step at u = 0.5 (dark left, bright right); tile-border
    step at u = 0 is not used."""
    x = np.arange(TILE) + 0.5 - TILE / 2
    row = 0.5 + 0.3 * erf(x / (sigma * np.sqrt(2)))
    return np.tile(row.astype(np.float32), (TILE, 1))


@pytest.mark.parametrize("readout", [0.0, 0.03])
def test_rolling_shutter_rows_are_rendered_at_their_own_time(readout):
    cam = load_euroc_cam0()
    tile_m = 4.0                               # soft edges at y = +-2 on wall x = 4
    # a tall room so that the wall x = 4 fills every row
    scene = simple_scene((-4.0, -4.0, -3.0), (4.0, 4.0, 5.0), [edge_texture()], tile_m=tile_m)
    rd = Renderer(cam, scene)
    omega = 2.0                                # rad/s yaw, phone-like
    p_w_c = np.array([0.0, 0.0, 1.0])
    R0 = forward_camera(0.0)

    def R_w_c(t):
        return so3.exp(np.outer(t, [0.0, 0.0, omega])) @ R0

    t0 = 0.0
    H = cam.height
    rows = row_times(t0, readout, H)
    img = rd.render(R_w_c(rows), np.tile(p_w_c, (len(rows), 1)))
    z = np.linspace(-2.95, 4.95, 40001)

    def expected_column(y_edge, r, t):
        """Column where the wall's vertical line y = y_edge crosses row r when the
        camera has its pose of time t (analytic projection, with distortion)."""
        P_w = np.column_stack([np.full(z.size, 4.0), np.full(z.size, y_edge), z])
        uv, _ = cam.project((P_w - p_w_c) @ R_w_c(np.array([t]))[0])
        order = np.argsort(uv[:, 1])
        assert uv[order[0], 1] < r < uv[order[-1], 1]
        return np.interp(r, uv[order, 1], uv[order, 0])

    sample_rows = np.arange(20, H - 20, 10)
    for y_edge in (2.0, -2.0):
        measured, expected, expected_gs = [], [], []
        for r in sample_rows:
            # row r must show the world as seen at t0 + r tr / H
            u_exp = expected_column(y_edge, r, t0 + r * readout / H)
            c = int(round(u_exp))
            prof = img[r, c - 6:c + 7] - 0.5
            s = np.nonzero(np.diff(prof >= 0))[0]
            assert len(s) == 1, "edge not found near column %.1f in row %d" % (u_exp, r)
            k = s[0]
            measured.append(c - 6 + k + prof[k] / (prof[k] - prof[k + 1]))
            expected.append(u_exp)
            expected_gs.append(expected_column(y_edge, r, t0))
        measured, expected, expected_gs = map(np.array, (measured, expected, expected_gs))
        # a ~4 px soft edge, sampled once per pixel and located by linear
        # interpolation: measured max error 0.02 px
        assert np.abs(measured - expected).max() < 0.05
        skew = measured[-1] - measured[0]
        assert skew == pytest.approx(expected[-1] - expected[0], abs=0.1)
        # the rolling-shutter part of the skew is f * omega * (time between the
        # first and last sampled rows): 23.4 px here, vs 0 for a global shutter
        rs_part = skew - (expected_gs[-1] - expected_gs[0])
        span = (sample_rows[-1] - sample_rows[0]) * readout / H
        assert abs(rs_part) == pytest.approx(cam.fx * omega * span, rel=0.1, abs=0.1)


def test_simulation_row_times_follow_readout(short_scenario):
    sc = short_scenario(camera={"shutter": "rolling", "readout_time": 0.03})
    sim = Simulation(sc, seed=0)
    rows = sim.frame_row_times(3)
    H = sim.camera.height
    np.testing.assert_allclose(rows, sim.frame_t[3] + np.arange(H) * 0.03 / H, atol=1e-12)
    np.testing.assert_allclose((sim.mid_ns - sim.frame_ns) * 1e-9, 0.015, atol=1e-9)


def test_scaled_camera_keeps_the_optics(short_scenario):
    """camera.scale renders a smaller sensor with the same field of view (used
    for quick experiments): a point projects to the same place in scaled pixel
    units, u_s = (u + 0.5) s - 0.5."""
    sc = short_scenario(camera={"scale": 0.25})
    sim = Simulation(sc, seed=0)
    full = load_euroc_cam0()
    cam = sim.camera
    assert (cam.width, cam.height) == (188, 120)
    P_c = np.array([[0.3, -0.2, 1.0], [-0.5, 0.4, 2.0], [0.0, 0.0, 3.0]])
    uv_full, _ = full.project(P_c)
    uv_s, _ = cam.project(P_c)
    np.testing.assert_allclose(uv_s, (uv_full + 0.5) * 0.25 - 0.5, atol=1e-9)
    img = sim.image(0)
    assert img.shape == (120, 188) and img.dtype == np.uint8 and img.std() > 10


def test_rendered_images_are_well_exposed_and_textured(short_scenario):
    """Real scene, real textures: EuRoC-like brightness (EuRoC cam0 averages
    ~100-150 grey levels), little saturation, texture everywhere but the weakly
    textured faces, and images that change with motion."""
    sim = Simulation(short_scenario(), seed=2)
    imgs = [sim.image(i) for i in (0, len(sim.frame_ns) // 2, len(sim.frame_ns) - 1)]
    for img in imgs:
        assert img.shape == (480, 752) and img.dtype == np.uint8
        assert 60 < img.mean() < 190
        assert np.mean(img >= 250) < 0.02 and np.mean(img <= 5) < 0.02
        # local contrast (Sobel) over most of the image: trackable texture
        gx = cv2.Sobel(img.astype(np.float32), cv2.CV_32F, 1, 0)
        assert np.mean(np.abs(gx) > 20) > 0.2
        assert len(cv2.goodFeaturesToTrack(img, 150, 0.01, 30)) >= 100
    atlas = sim.scene.atlas.image            # textures are reflectances in [0, 1]
    assert atlas.dtype == np.float32 and 0.0 <= atlas.min() and atlas.max() <= 1.0
