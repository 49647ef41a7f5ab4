"""Vectorised ray caster: every output pixel's ray (from the cached undistorted
ray table, so images carry the true radial-tangential distortion) is
intersected with the room and the boxes; the hit face's texture is sampled
trilinearly from the mip atlas.

Each image row may have its own camera pose (rolling shutter): poses are given
per row, shape (H,3,3)/(H,3), or once, shape (1,3,3)/(1,3) (global shutter).

Speed notes: per-face quantities are looked up with cv2.LUT on uint8 face ids
(about twice as fast as numpy fancy indexing), and selections use np.copyto
with a mask instead of np.where.
"""
import numpy as np
import cv2

NEAR = 1e-3


def _keep_freed_memory():
    """Each frame allocates ~20 MB of 1-3 MB temporaries. glibc serves blocks
    that large with mmap and returns them on free, so every frame page-faults
    them in again (measured: 5000 faults and ~12 ms of system time per frame).
    Raising the mmap and trim thresholds keeps them in the heap for reuse;
    the footprint stays constant, it does not grow with the sequence."""
    try:
        import ctypes
        libc = ctypes.CDLL("libc.so.6")
        M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
        libc.mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024)
        libc.mallopt(M_TRIM_THRESHOLD, 256 * 1024 * 1024)
    except (OSError, AttributeError):
        pass


def row_times(t_first, readout_time, height):
    """Capture time of every row: row r at t_first + r * tr / H (a single time
    for a global shutter, readout_time 0)."""
    if readout_time <= 0:
        return np.array([float(t_first)])
    return float(t_first) + np.arange(height) * (float(readout_time) / height)


def _lut_table(values, dtype=np.float32):
    tab = np.zeros(256, dtype)
    tab[:len(values)] = values
    return tab


def _lut(idx_u8, table):
    return cv2.LUT(idx_u8, table)


class Renderer:
    def __init__(self, camera, scene, lod_bias=0.5):
        _keep_freed_memory()
        self.camera, self.scene = camera, scene
        x, y, fp = camera.rays()
        self.xn = x.astype(np.float32)
        self.yn = y.astype(np.float32)
        rnorm = np.sqrt(x * x + y * y + 1.0)
        self.rnorm = rnorm.astype(np.float32)
        # Footprint (m per unit camera depth) of a pixel seen head-on: normalised
        # plane footprint * |r| (distance per depth) * cos^1.5 (off-axis tilt)
        self.fp_log2 = np.log2(fp * rnorm ** -0.5).astype(np.float32)
        self.H, self.W = camera.height, camera.width
        self.ray_bounds = (x.min(), x.max(), y.min(), y.max())
        s = scene
        if s.n_faces > 255:
            raise ValueError("scene has %d faces; at most 255 are supported" % s.n_faces)
        at = s.atlas
        self.n_levels = at.n_levels
        if at.n_tiles * at.n_levels > 256:
            raise ValueError("texture atlas too large (%d tiles)" % at.n_tiles)
        n = np.zeros((s.n_faces, 3))
        n[np.arange(s.n_faces), s.axis] = 1.0
        cu = np.zeros((s.n_faces, 3))
        cv = np.zeros((s.n_faces, 3))
        for f in range(s.n_faces):
            ua, va = s.face_uv_axes(f)
            cu[f, ua] = s.su[f]
            cv[f, va] = s.sv[f]
        self.t_n = [_lut_table(n[:, a]) for a in range(3)]
        self.t_cu = [_lut_table(cu[:, a]) for a in range(3)]
        self.t_cv = [_lut_table(cv[:, a]) for a in range(3)]
        self.t_ou = _lut_table(s.ou)
        self.t_ov = _lut_table(s.ov)
        self.t_shade = _lut_table(s.shade)
        # lod_bias 0.5: textures are prefiltered over ~1.4 pixels, like a real
        # lens and pixel aperture; without it point sampling jitters edges by 0.1 px
        self.t_dens = _lut_table(np.log2(s.density) + lod_bias)
        self.t_tilebase = _lut_table(s.tile * at.n_levels, np.uint8)
        # (tile, level) tables, index tile*n_levels + level; the -0.5 puts texel
        # centres at integer atlas coordinates (cv2.remap convention)
        k_ox0 = np.zeros(at.n_tiles * at.n_levels)
        k_oy0, k_ox1, k_oy1, k_size = (np.zeros_like(k_ox0) for _ in range(4))
        for tile in range(at.n_tiles):
            for L in range(at.n_levels):
                L1 = min(L + 1, at.n_levels - 1)
                k = tile * at.n_levels + L
                k_ox0[k], k_oy0[k] = at.ox[L, tile] - 0.5, at.oy[L, tile] - 0.5
                k_ox1[k], k_oy1[k] = at.ox[L1, tile] - 0.5, at.oy[L1, tile] - 0.5
                k_size[k] = at.size[L]
        self.t_ox0, self.t_oy0 = _lut_table(k_ox0), _lut_table(k_oy0)
        self.t_ox1, self.t_oy1 = _lut_table(k_ox1), _lut_table(k_oy1)
        self.t_size = _lut_table(k_size)
        # 8-bit atlas: a third less remap time than float32 (cache footprint);
        # the half-level quantisation is far below the sensor noise
        self.atlas = np.clip(at.image * 255.0 + 0.5, 0, 255).astype(np.uint8)
        self.box_corners = [np.array([[lo[0] if i & 1 == 0 else hi[0],
                                       lo[1] if i & 2 == 0 else hi[1],
                                       lo[2] if i & 4 == 0 else hi[2]] for i in range(8)])
                            for lo, hi in s.boxes]

    # ---- culling -------------------------------------------------------------
    def _box_rect(self, b, R_w_c_list, p_w_c_list):
        """Pixel rectangle (r0, r1, c0, c1) that contains box b for all given poses,
        or None if it is not in view for any of them."""
        cam = self.camera
        xs, ys = [], []
        for R_w_c, p_w_c in zip(R_w_c_list, p_w_c_list):
            p_c = (self.box_corners[b] - p_w_c) @ R_w_c
            z = p_c[:, 2]
            if np.all(z <= NEAR):
                continue
            if np.any(z <= 0.05):
                return 0, self.H, 0, self.W
            xs.append(p_c[:, 0] / z)
            ys.append(p_c[:, 1] / z)
        if not xs:
            return None
        x_lo, x_hi, y_lo, y_hi = self.ray_bounds
        bx0, bx1 = max(min(map(np.min, xs)), x_lo), min(max(map(np.max, xs)), x_hi)
        by0, by1 = max(min(map(np.min, ys)), y_lo), min(max(map(np.max, ys)), y_hi)
        if bx0 >= bx1 or by0 >= by1:
            return None
        # the distortion is a monotonic homeomorphism of the plane, so the image
        # of the rectangle's boundary bounds the image of its inside
        s = np.linspace(0, 1, 17)
        ex = np.concatenate([bx0 + (bx1 - bx0) * s, np.full(17, bx1), bx1 - (bx1 - bx0) * s, np.full(17, bx0)])
        ey = np.concatenate([np.full(17, by0), by0 + (by1 - by0) * s, np.full(17, by1), by1 - (by1 - by0) * s])
        xd, yd = cam.distort(ex, ey)
        u, v = cam.fx * xd + cam.cx, cam.fy * yd + cam.cy
        c0 = int(max(0, np.floor(u.min()) - 3))
        c1 = int(min(self.W, np.ceil(u.max()) + 4))
        r0 = int(max(0, np.floor(v.min()) - 3))
        r1 = int(min(self.H, np.ceil(v.max()) + 4))
        if r0 >= r1 or c0 >= c1:
            return None
        return r0, r1, c0, c1

    # ---- casting -------------------------------------------------------------
    def cast(self, R_w_c, p_w_c, cull_poses=None):
        """Depth t along the rays (x_n, y_n, 1) (= camera z of the hit), uint8 face
        id, the world ray components r and camera centres c (per row or one)."""
        R = np.asarray(R_w_c, np.float64).reshape(-1, 3, 3)
        p = np.asarray(p_w_c, np.float64).reshape(-1, 3)
        Rf = R.astype(np.float32)
        xn, yn = self.xn, self.yn
        r = [Rf[:, a, 0, None] * xn + Rf[:, a, 1, None] * yn + Rf[:, a, 2, None] for a in range(3)]
        c = [p[:, a, None].astype(np.float32) for a in range(3)]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            inv = [np.float32(1.0) / r[a] for a in range(3)]
            lo, hi = self.scene.room_lo, self.scene.room_hi
            t_ax = [np.maximum((np.float32(lo[a]) - c[a]) * inv[a],
                               (np.float32(hi[a]) - c[a]) * inv[a]) for a in range(3)]
            pos = [(r[a] > 0).view(np.uint8) for a in range(3)]
            neg = [np.uint8(2 * a + 1) - pos[a] for a in range(3)]   # box face entered
            # room: face 2a + (r_a > 0) of the axis whose wall is reached first
            t = t_ax[2].copy()
            face = pos[2] + np.uint8(4)
            m = t_ax[1] < t
            np.copyto(t, t_ax[1], where=m)
            np.copyto(face, pos[1] + np.uint8(2), where=m)
            m = t_ax[0] < t
            np.copyto(t, t_ax[0], where=m)
            np.copyto(face, pos[0], where=m)
            if cull_poses is None:
                idx = [0, len(R) // 2, len(R) - 1] if len(R) > 1 else [0]
                cull_poses = ([R[i] for i in idx], [p[i] for i in idx])
            per_row = len(R) > 1
            for b, (blo, bhi) in enumerate(self.scene.boxes):
                rect = self._box_rect(b, *cull_poses)
                if rect is None:
                    continue
                r0, r1, c0, c1 = rect
                sl = (slice(r0, r1), slice(c0, c1))
                rs = slice(r0, r1) if per_row else slice(0, 1)
                for a in range(3):
                    ia = inv[a][sl]
                    t1 = (np.float32(blo[a]) - c[a][rs]) * ia
                    t2 = (np.float32(bhi[a]) - c[a][rs]) * ia
                    near = np.minimum(t1, t2)
                    far = np.maximum(t1, t2)
                    if a == 0:
                        tn, tf, fid = near, far, neg[0][sl].copy()
                    else:
                        m = near > tn
                        np.copyto(fid, neg[a][sl], where=m)
                        np.maximum(tn, near, out=tn)
                        np.minimum(tf, far, out=tf)
                ts = t[sl]
                hit = (tn <= tf) & (tn > NEAR) & (tn < ts)
                if not hit.any():
                    continue
                np.copyto(ts, tn, where=hit)
                fid += np.uint8(6 + 6 * b)
                np.copyto(face[sl], fid, where=hit)
        return t, face, r, c

    # ---- shading -------------------------------------------------------------
    def render(self, R_w_c, p_w_c):
        """Scene radiance in [0, 1] (float32, H x W) for per-row or single poses."""
        t, face, r, c = self.cast(R_w_c, p_w_c)
        P = [c[a] + t * r[a] for a in range(3)]
        U = (_lut(face, self.t_cu[0]) * P[0] + _lut(face, self.t_cu[1]) * P[1]
             + _lut(face, self.t_cu[2]) * P[2] + _lut(face, self.t_ou))
        V = (_lut(face, self.t_cv[0]) * P[0] + _lut(face, self.t_cv[1]) * P[1]
             + _lut(face, self.t_cv[2]) * P[2] + _lut(face, self.t_ov))
        U -= np.floor(U)
        V -= np.floor(V)
        # mip level = log2(texels per pixel); the footprint is enlarged by
        # 1/sqrt(cos(incidence)), between the minor and the major axis of the
        # pixel's footprint ellipse on the surface
        r_n = np.abs(_lut(face, self.t_n[0]) * r[0] + _lut(face, self.t_n[1]) * r[1]
                     + _lut(face, self.t_n[2]) * r[2])
        with np.errstate(divide="ignore"):
            level = (np.log2(t) + self.fp_log2 + _lut(face, self.t_dens)
                     + np.float32(0.5) * np.log2(self.rnorm / r_n))
        np.clip(level, 0, self.n_levels - 1.001, out=level)
        L0 = level.astype(np.uint8)
        frac = level - L0
        k = _lut(face, self.t_tilebase) + L0
        size0 = _lut(k, self.t_size)
        X0 = _lut(k, self.t_ox0) + U * size0
        Y0 = _lut(k, self.t_oy0) + V * size0
        size0 *= np.float32(0.5)
        X1 = _lut(k, self.t_ox1) + U * size0
        Y1 = _lut(k, self.t_oy1) + V * size0
        s0 = cv2.remap(self.atlas, X0, Y0, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        s1 = cv2.remap(self.atlas, X1, Y1, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        s0 = s0.astype(np.float32)
        s1 = s1.astype(np.float32)
        s1 -= s0
        s1 *= frac
        s0 += s1
        s0 *= _lut(face, self.t_shade) * np.float32(1.0 / 255.0)
        if self.scene.light:
            light = None
            for k, phase, amp in self.scene.light:
                arg = (np.float32(k[0]) * P[0] + np.float32(k[1]) * P[1]
                       + np.float32(k[2]) * P[2] + np.float32(phase))
                term = np.cos(arg, out=arg)
                term *= np.float32(amp)
                light = term if light is None else light + term
            light += np.float32(1.0)
            s0 *= light
        return s0
