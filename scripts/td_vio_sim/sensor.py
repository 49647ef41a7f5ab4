"""Image sensor: exposure gain, vignetting, optics blur, shot and read noise,
8-bit quantisation."""
import numpy as np
import cv2

NOISE_BANK = 12
NOISE_MARGIN = 32


class Sensor:
    def __init__(self, camera, cfg, rng):
        self.cfg = cfg
        H, W = camera.height, camera.width
        v, u = np.mgrid[0:H, 0:W].astype(np.float32)
        r2 = ((u - camera.cx) / (W / 2)) ** 2 + ((v - camera.cy) / (H / 2)) ** 2
        r2 /= r2.max()
        self.scale = (255.0 * cfg["gain"] * (1.0 - cfg["vignetting"] * r2)).astype(np.float32)
        self.rng = rng
        self.H, self.W = H, W
        # A bank of unit-variance noise frames, read at random offsets: drawing
        # 360k normals per frame would cost more than the rendering of a box.
        self.bank = rng.standard_normal(
            (NOISE_BANK, H + NOISE_MARGIN, W + NOISE_MARGIN), dtype=np.float32)
        self.exposure_phase = rng.uniform(0, 2 * np.pi)

    def exposure_gain(self, t_rel):
        c = self.cfg
        return 1.0 + c["exposure_variation"] * np.sin(
            2 * np.pi * t_rel / c["exposure_period"] + self.exposure_phase)

    def expose(self, radiance, t_rel, noise=True):
        img = radiance * (self.scale * np.float32(self.exposure_gain(t_rel)))
        if self.cfg["blur_sigma"] > 0:
            img = cv2.GaussianBlur(img, (0, 0), self.cfg["blur_sigma"])
        if noise and (self.cfg["read_noise"] > 0 or self.cfg["shot_noise"] > 0):
            k = int(self.rng.integers(NOISE_BANK))
            dy, dx = self.rng.integers(NOISE_MARGIN, size=2)
            n = self.bank[k, dy:dy + self.H, dx:dx + self.W]
            sigma = np.sqrt(np.maximum(img, 0) * np.float32(self.cfg["shot_noise"])
                            + np.float32(self.cfg["read_noise"] ** 2))
            img += n * sigma
        img += np.float32(0.5)
        np.clip(img, 0, 255, out=img)
        return img.astype(np.uint8)
