"""A closed, textured room sized to the trajectory, with boxes and pillars,
optionally a plain one (painted walls and ceiling) with posters on the walls.

Every surface is an axis-aligned rectangle (a face of the room or of a box),
textured by repeating one tile of the texture atlas. The atlas holds each tile
at all mip levels (box-filtered halvings) with a wrapped border, so bilinear
lookups never bleed between tiles and trilinear filtering avoids aliasing.
"""
import numpy as np
import cv2
from scipy import ndimage

from .paths import textures_dir

TILE = 512          # texels per tile side at mip level 0
PAD = 2             # wrapped border around every tile, in texels
MIN_LEVEL_SIZE = 4
PAINT_CONTRAST = 0.012  # relative std of a painted wall's reflectance
POSTER_DEPTH = 0.01     # m: a poster is a thin box against a wall

TEXTURE_FILES = ["brick.png", "grass.png", "gravel.png", "horse.png", "coffee.png",
                 "chelsea.png", "camera.png", "astronaut.png", "rocket.jpg",
                 "hubble_deep_field.jpg"]


def _imread_quiet(path):
    """cv2.imread without libpng's warnings about the photos' sRGB profiles."""
    import os
    import sys
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            return cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def load_texture(path, size=TILE):
    img = _imread_quiet(path)
    if img is None:
        raise FileNotFoundError("cannot read texture %s" % path)
    h, w = img.shape
    s = min(h, w)
    img = img[(h - s) // 2:(h - s) // 2 + s, (w - s) // 2:(w - s) // 2 + s]
    img = cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA)
    img = img.astype(np.float32) / 255.0
    # equal brightness and contrast for all photographs (the Hubble field is
    # nearly black, the horse silhouette nearly binary)
    img = np.clip(0.5 + (img - img.mean()) * (0.2 / max(float(img.std()), 1e-3)), 0.02, 1.0)
    # Textures repeat on large faces. Seamless ones tile as they are; for
    # photographs, cross-fade the borders with the half-shifted copy so the
    # tiling seams are not sharp artificial edges.
    interior = 0.5 * (np.abs(np.diff(img, axis=0)).mean() + np.abs(np.diff(img, axis=1)).mean())
    seam = 0.5 * (np.abs(img[0] - img[-1]).mean() + np.abs(img[:, 0] - img[:, -1]).mean())
    if seam < 1.5 * interior:
        return img
    shifted = np.roll(img, (size // 2, size // 2), axis=(0, 1))
    ramp = np.abs(np.linspace(-1, 1, size, dtype=np.float32))
    wgt = np.clip((np.maximum(ramp[:, None], ramp[None, :]) - 0.8) / 0.2, 0, 1)
    return img * (1 - wgt) + shifted * wgt


def weak_texture(rng, size=TILE, contrast=0.04, mean=0.65):
    """Nearly uniform surface (painted wall): smooth low-contrast blotches."""
    n = rng.standard_normal((size, size)).astype(np.float32)
    n = ndimage.gaussian_filter(n, 24.0, mode="wrap")    # periodic: tiles seamlessly
    n /= max(float(n.std()), 1e-6)
    return np.clip(mean + contrast * n, 0, 1).astype(np.float32)


class TextureAtlas:
    def __init__(self, tiles):
        self.n_tiles = len(tiles)
        levels = []
        size = TILE
        while size >= MIN_LEVEL_SIZE:
            levels.append(size)
            size //= 2
        self.n_levels = len(levels)
        cell = TILE + 2 * PAD
        heights = [s + 2 * PAD for s in levels]
        atlas = np.zeros((sum(heights), self.n_tiles * cell), np.float32)
        # per (level, tile): x/y of texel (0, 0) (after the pad), tile size in texels
        self.ox = np.zeros((self.n_levels, self.n_tiles), np.float32)
        self.oy = np.zeros((self.n_levels, self.n_tiles), np.float32)
        self.size = np.array(levels, np.float32)
        y = 0
        for L, s in enumerate(levels):
            for k, tile in enumerate(tiles):
                img = tile
                for _ in range(L):
                    img = cv2.resize(img, (img.shape[1] // 2, img.shape[0] // 2),
                                     interpolation=cv2.INTER_AREA)
                x = k * cell
                atlas[y:y + s + 2 * PAD, x:x + s + 2 * PAD] = np.pad(img, PAD, mode="wrap")
                self.ox[L, k] = x + PAD
                self.oy[L, k] = y + PAD
            y += s + 2 * PAD
        self.image = atlas


class Scene:
    """Faces are stored as arrays; index f describes the face:
    axis[f] (normal axis 0/1/2), uax/vax (world axes spanned by texture u, v),
    su/sv (tiles per metre, signed), ou/ov (tile offsets), tile[f], shade[f].
    Room faces are 0..5 in the order x-min, x-max, y-min, y-max, floor, ceiling;
    box b owns faces 6+6b .. 11+6b in the same order."""

    def __init__(self, room_lo, room_hi, boxes, face_props, atlas, light=()):
        # light: (k_w (3,), phase, amplitude) terms of a world-fixed smooth
        # illumination 1 + sum a cos(k . p + phase), so a surface point keeps its
        # brightness while brightness varies across the room
        self.light = [(np.asarray(k, float), float(ph), float(a)) for k, ph, a in light]
        self.room_lo = np.asarray(room_lo, float)
        self.room_hi = np.asarray(room_hi, float)
        self.boxes = [(np.asarray(lo, float), np.asarray(hi, float)) for lo, hi in boxes]
        self.atlas = atlas
        self.n_faces = 6 + 6 * len(self.boxes)
        props = face_props
        self.axis = np.array([f["axis"] for f in props], np.int8)
        for key in ("su", "sv", "ou", "ov", "shade"):
            setattr(self, key, np.array([f[key] for f in props], np.float32))
        self.tile = np.array([f["tile"] for f in props], np.int32)
        # texels per metre at level 0 (tiles are square and isotropic)
        self.density = np.abs(self.su) * TILE

    def face_uv_axes(self, f):
        a = int(self.axis[f])
        return (1, 2) if a == 0 else ((0, 2) if a == 1 else (0, 1))


def _face(axis, tile, tile_m, rng, shade, flip_v=True):
    s = 1.0 / tile_m
    return dict(axis=axis, tile=tile, su=s, sv=-s if (flip_v and axis != 2) else s,
                ou=rng.uniform(0, 1), ov=rng.uniform(0, 1), shade=shade)


# Light mostly from above and one side: faces of a box differ in brightness,
# which gives boxes visible edges even where two faces share a texture.
_SHADE = {(0, 0): 0.80, (0, 1): 0.92, (1, 0): 0.72, (1, 1): 0.86, (2, 0): 0.62, (2, 1): 1.0}


def build_scene(rng, positions, cfg, textures=None):
    """positions: (N,3) trajectory samples (body) the room must contain, with
    clearance around them kept free of boxes."""
    cfg = dict(cfg)
    pmin, pmax = positions.min(axis=0), positions.max(axis=0)
    margin = float(cfg.get("margin", 1.5))
    min_size = np.asarray(cfg.get("min_size", [8.0, 8.0, 4.0]), float)
    if cfg.get("size") is not None:
        size = np.asarray(cfg["size"], float)
        center = np.asarray(cfg.get("center") or 0.5 * (pmin + pmax), float)
        lo, hi = center - size / 2, center + size / 2
        lo[2] = min(0.0, pmin[2] - 0.8) if cfg.get("center") is None else lo[2]
        hi[2] = lo[2] + size[2]
    else:
        size = np.maximum(pmax - pmin + 2 * margin, min_size)
        center = 0.5 * (pmin + pmax)
        lo, hi = center - size / 2, center + size / 2
        lo[2] = min(0.0, pmin[2] - 0.8)
        hi[2] = max(lo[2] + min_size[2], pmax[2] + 1.2)
    if np.any(pmin < lo + 0.3) or np.any(pmax > hi - 0.3):
        raise ValueError("scene.size %s does not contain the trajectory (%s .. %s)"
                         % (list(size), pmin.round(2).tolist(), pmax.round(2).tolist()))

    if textures is None:
        tiles = [load_texture(textures_dir() / name) for name in TEXTURE_FILES]
    else:
        tiles = list(textures)
    n_photo = len(tiles)
    n_weak = 2
    tiles += [weak_texture(rng, mean=m) for m in (0.7, 0.5)][:n_weak]
    plain = cfg.get("room_texture", "mixed") == "plain"
    n_paint = 0
    if plain:
        # painted walls: far fainter than the weakly textured faces; under
        # sensor noise a tracker finds nothing on them that it can follow
        tiles += [weak_texture(rng, contrast=PAINT_CONTRAST, mean=m) for m in (0.72, 0.6)]
        n_paint = 2
    atlas = TextureAtlas(tiles)

    weak_frac = float(cfg.get("weak_texture_fraction", 0.15))
    tile_m = float(cfg.get("texture_tile_m", 1.6))

    def pick_tile():
        if rng.uniform() < weak_frac:
            return n_photo + int(rng.integers(n_weak))
        return int(rng.integers(n_photo))

    props = []
    for axis in range(3):
        for side in range(2):
            # plain room: walls and ceiling painted; the floor keeps its chance of a photo
            painted = plain and not (axis == 2 and side == 0)
            tile = n_photo + n_weak + int(rng.integers(n_paint)) if painted else pick_tile()
            props.append(_face(axis, tile, tile_m * rng.uniform(0.8, 1.4), rng,
                               _SHADE[(axis, 1 - side)]))
    boxes = []
    clearance = float(cfg.get("clearance", 0.8))
    sub = positions[:: max(1, len(positions) // 2000)]

    def free(blo, bhi):
        d = np.maximum(np.maximum(blo - clearance - sub, sub - bhi - clearance), 0)
        return not np.any(np.all(d <= 0, axis=1))

    n_boxes, n_pillars = int(cfg.get("boxes", 10)), int(cfg.get("pillars", 3))
    for b in range(n_boxes + n_pillars):
        pillar = b >= n_boxes
        for _ in range(500):
            if pillar:
                w = rng.uniform(0.3, 0.6, 2)
                h = hi[2] - lo[2]
            else:
                w = rng.uniform(0.4, 1.4, 2)
                h = rng.uniform(0.3, min(2.2, hi[2] - lo[2]))
            cxy = rng.uniform(lo[:2] + w / 2 + 0.05, hi[:2] - w / 2 - 0.05)
            blo = np.array([cxy[0] - w[0] / 2, cxy[1] - w[1] / 2, lo[2]])
            bhi = np.array([cxy[0] + w[0] / 2, cxy[1] + w[1] / 2, lo[2] + h])
            if free(blo, bhi):
                boxes.append((blo, bhi))
                tile = pick_tile()
                btile_m = rng.uniform(0.5, 1.2)
                for axis in range(3):
                    for side in range(2):
                        props.append(_face(axis, tile, btile_m, rng, _SHADE[(axis, side)]))
                break
    light = []
    amp = float(cfg.get("lighting_variation", 0.2))
    for _ in range(2 if amp > 0 else 0):
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        wavelength = rng.uniform(3.0, 8.0)
        light.append((direction * 2 * np.pi / wavelength, rng.uniform(0, 2 * np.pi), amp / 2))
    n_posters = int(cfg.get("posters", 0))
    if n_posters > 0:
        boxes += _hang_posters(rng, lo, hi, n_posters, n_photo, props, free)
    return Scene(lo, hi, boxes, props, atlas, light)


def _hang_posters(rng, lo, hi, n_posters, n_photo, props, free):
    """Photographs of 0.4-1.0 m hung on the walls at 0.9-2.2 m (centre), not
    overlapping each other; each is a thin box whose face shows one tile of a
    photo, aligned with its corner. Appends face properties to `props` and
    returns the new boxes."""
    posters = []
    wall_len = np.array([hi[1] - lo[1], hi[1] - lo[1], hi[0] - lo[0], hi[0] - lo[0]])
    for _ in range(n_posters):
        for _ in range(100):
            wall = int(rng.choice(4, p=wall_len / wall_len.sum()))
            axis, side = wall // 2, wall % 2            # wall x-min, x-max, y-min, y-max
            along = 1 - axis
            w, h = rng.uniform(0.4, 1.0, 2)
            z_low = max(lo[2] + 0.9, lo[2] + h / 2 + 0.3)
            zc = rng.uniform(z_low, max(z_low, min(lo[2] + 2.2, hi[2] - h / 2 - 0.2)))
            ac = rng.uniform(lo[along] + w / 2 + 0.2, hi[along] - w / 2 - 0.2)
            blo, bhi = np.zeros(3), np.zeros(3)
            blo[along], bhi[along] = ac - w / 2, ac + w / 2
            blo[2], bhi[2] = zc - h / 2, zc + h / 2
            if side == 0:
                blo[axis], bhi[axis] = lo[axis], lo[axis] + POSTER_DEPTH
            else:
                blo[axis], bhi[axis] = hi[axis] - POSTER_DEPTH, hi[axis]
            overlaps = any(np.all(blo < qhi + 0.1) and np.all(qlo < bhi + 0.1) for qlo, qhi in posters)
            if not overlaps and free(blo, bhi):
                break
        else:
            continue
        posters.append((blo, bhi))
        tile = int(rng.integers(n_photo))
        size = max(w, h)
        for f_axis in range(3):
            for f_side in range(2):
                face = _face(f_axis, tile, size, rng, _SHADE[(f_axis, f_side)])
                # the photo starts at the poster's corner instead of a random offset
                ua, va = (1, 2) if f_axis == 0 else ((0, 2) if f_axis == 1 else (0, 1))
                face["ou"] = (-face["su"] * blo[ua]) % 1.0
                face["ov"] = (-face["sv"] * (bhi[va] if face["sv"] < 0 else blo[va])) % 1.0
                props.append(face)
    return posters


def simple_scene(room_lo, room_hi, tiles, tile_m=1.0, boxes=(), face_tiles=None):
    """Deterministic scene (tests, calibration targets): texture offsets zero,
    unit shading; face_tiles optionally gives the tile index of every face."""
    boxes = [(np.asarray(lo, float), np.asarray(hi, float)) for lo, hi in boxes]
    n_faces = 6 + 6 * len(boxes)
    props = []
    for f in range(n_faces):
        axis = (f % 6) // 2
        tile = 0 if face_tiles is None else int(face_tiles[f])
        s = 1.0 / tile_m
        props.append(dict(axis=axis, tile=tile, su=s, sv=-s if axis != 2 else s,
                          ou=0.0, ov=0.0, shade=1.0))
    return Scene(room_lo, room_hi, boxes, props, TextureAtlas(list(tiles)))
