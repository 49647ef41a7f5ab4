"""Pinhole + radial-tangential camera (EuRoC cam0, or one given in the scenario)
and its per-pixel ray table.

Pixel coordinates follow OpenCV: integer (u, v) is the centre of a pixel.
"""
import functools

import numpy as np
import yaml

from .paths import cam0_yaml


def read_asl_yaml(path):
    """ASL sensor.yaml files start with the OpenCV '%YAML:1.0' line, which is not
    valid YAML 1.1; drop it before parsing."""
    with open(path) as f:
        text = "".join(line for line in f if not line.startswith("%YAML"))
    return yaml.safe_load(text)


class Camera:
    def __init__(self, width, height, intrinsics, distortion, T_b_c, rate_hz=20.0,
                 description="EuRoC cam0"):
        self.width, self.height = int(width), int(height)
        self.description = description
        self.fx, self.fy, self.cx, self.cy = [float(x) for x in intrinsics]
        self.k1, self.k2, self.p1, self.p2 = [float(x) for x in distortion]
        self.T_b_c = np.asarray(T_b_c, dtype=float).reshape(4, 4)
        self.rate_hz = float(rate_hz)
        self._rays = None

    @property
    def K(self):
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def distort(self, x, y):
        r2 = x * x + y * y
        radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2
        xd = x * radial + 2 * self.p1 * x * y + self.p2 * (r2 + 2 * x * x)
        yd = y * radial + self.p1 * (r2 + 2 * y * y) + 2 * self.p2 * x * y
        return xd, yd

    def _distort_jacobian(self, x, y):
        r2 = x * x + y * y
        radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2
        drad = 2 * self.k1 + 4 * self.k2 * r2          # d radial / d(r2) * 2
        j00 = radial + x * drad * x + 2 * self.p1 * y + self.p2 * 6 * x
        j01 = x * drad * y + 2 * self.p1 * x + self.p2 * 2 * y
        j10 = y * drad * x + self.p1 * 2 * x + 2 * self.p2 * y
        j11 = radial + y * drad * y + self.p1 * 6 * y + 2 * self.p2 * x
        return j00, j01, j10, j11

    def undistort(self, xd, yd, iterations=20):
        """Inverse of distort() by Newton's method (float64, converges to ~1e-15)."""
        x, y = np.array(xd, dtype=float), np.array(yd, dtype=float)
        for _ in range(iterations):
            fx_, fy_ = self.distort(x, y)
            ex, ey = fx_ - xd, fy_ - yd
            j00, j01, j10, j11 = self._distort_jacobian(x, y)
            det = j00 * j11 - j01 * j10
            x = x - (j11 * ex - j01 * ey) / det
            y = y - (-j10 * ex + j00 * ey) / det
        return x, y

    def project(self, p_c):
        """Camera-frame points (N,3) -> pixels (N,2) and a mask of points in front."""
        p_c = np.asarray(p_c, dtype=float)
        z = p_c[:, 2]
        front = z > 1e-6
        zs = np.where(front, z, 1.0)
        xd, yd = self.distort(p_c[:, 0] / zs, p_c[:, 1] / zs)
        return np.column_stack([self.fx * xd + self.cx, self.fy * yd + self.cy]), front

    def rays(self):
        """Per-pixel undistorted normalised coordinates (x_n, y_n) (rays (x_n, y_n, 1)
        in the camera frame) and the pixel footprint: the side (in normalised
        units) of the area a pixel covers, used for texture filtering."""
        if self._rays is None:
            v, u = np.mgrid[0:self.height, 0:self.width].astype(float)
            xd = (u - self.cx) / self.fx
            yd = (v - self.cy) / self.fy
            x, y = self.undistort(xd, yd)
            j00, j01, j10, j11 = self._distort_jacobian(x, y)
            footprint = 1.0 / np.sqrt(np.abs(j00 * j11 - j01 * j10) * self.fx * self.fy)
            self._rays = (x, y, footprint)
        return self._rays

    def scaled(self, factor):
        """Same optics on a smaller sensor (for quick tests): intrinsics scale."""
        return Camera(round(self.width * factor), round(self.height * factor),
                      [self.fx * factor, self.fy * factor,
                       (self.cx + 0.5) * factor - 0.5, (self.cy + 0.5) * factor - 0.5],
                      [self.k1, self.k2, self.p1, self.p2], self.T_b_c, self.rate_hz,
                      self.description)


@functools.lru_cache(maxsize=4)
def _load(path):
    d = read_asl_yaml(path)
    for key in ("resolution", "intrinsics", "distortion_coefficients", "T_BS"):
        if key not in d:
            raise KeyError("%s: missing key '%s'" % (path, key))
    if d.get("distortion_model", "radial-tangential") != "radial-tangential":
        raise ValueError("%s: only the radial-tangential model is supported" % path)
    return d


def load_euroc_cam0(path=None):
    path = str(path or cam0_yaml())
    d = _load(path)
    return Camera(d["resolution"][0], d["resolution"][1], d["intrinsics"],
                  d["distortion_coefficients"], np.array(d["T_BS"]["data"]).reshape(4, 4),
                  d.get("rate_hz", 20))


def from_scenario(cs):
    """The camera of a scenario's camera section: EuRoC cam0 or a pinhole
    (optionally radial-tangential) with the given T_b_c; camera.scale applied."""
    if cs.get("model", "euroc_cam0") == "pinhole":
        cam = Camera(cs["width"], cs["height"], [cs["fx"], cs["fy"], cs["cx"], cs["cy"]],
                     cs["distortion"], np.array(cs["T_b_c"]).reshape(4, 4), cs["rate_hz"],
                     description="scenario pinhole")
    else:
        cam = load_euroc_cam0()
        cam.rate_hz = cs["rate_hz"]
    if cs["scale"] < 1.0:
        cam = cam.scaled(cs["scale"])
    return cam
