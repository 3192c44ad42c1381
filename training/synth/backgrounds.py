"""Backdrops: photographs shipped in Debian packages, and procedural indoor rooms / outdoor grounds.

Photos are read at generation time from the installed packages (never copied into the repository).
Each has a hand-measured horizon row (fraction of the photo height) so the camera pitch is derived
from where the crop puts the horizon, and the figure's feet stand on the photo's ground.  The split
of every backdrop is fixed here, so test backdrops never appear in training.
"""
import math
import os

import cv2
import numpy as np

from . import primitives as P

# id, path, licence, horizon (fraction of photo height), lowest ground row that can hold feet
# (fraction), usable x range (fractions), max distance (m) the scene's scale allows, indoor, split.
_BG = "/usr/share/backgrounds/"
_KDE = "/usr/share/wallpapers/%s/contents/images/2560x1440.jpg"
_CV = "/usr/share/doc/opencv-doc/examples/data/"
PHOTOS = [
    ("lomiri/Bridge", _BG + "Bridge_by_Sander_Klootwijk.jpg",
     "CC-BY-SA-4.0, Sander Klootwijk (lomiri-wallpapers-16.04)", 0.845, 0.86, (0.0, 1.0), 28, False, "train"),
    ("lomiri/Wine", _BG + "Wine_by_Jakkub_Mede.jpg",
     "CC-BY-4.0, Jakkub Mede (lomiri-wallpapers-16.04)", 0.36, 0.45, (0.05, 0.95), 4.5, True, "train"),
    ("lomiri/aitzgorri", _BG + "aitzgorri_by_Aitzol_Berasategi.jpg",
     "CC-BY-4.0, Aitzol Berasategi 2018 (lomiri-wallpapers-16.04)", 0.56, 0.62, (0.0, 1.0), 28, False, "train"),
    ("lomiri/picosdeeuropa", _BG + "picosdeeuropa_by_Aitzol_Berasategi.jpg",
     "CC-BY-4.0, Aitzol Berasategi 2018 (lomiri-wallpapers-16.04)", 0.50, 0.53, (0.0, 1.0), 28, False, "train"),
    ("plasma/ColdRipple", _KDE % "ColdRipple", "GPL-2+ (plasma-workspace-wallpapers)",
     0.52, 0.56, (0.3, 0.75), 28, False, "train"),
    ("plasma/EveningGlow", _KDE % "EveningGlow", "GPL-2+ (plasma-workspace-wallpapers)",
     0.47, 0.72, (0.0, 1.0), 28, False, "train"),
    ("plasma/BytheWater", _KDE % "BytheWater", "GPL-2+ (plasma-workspace-wallpapers)",
     0.20, 0.55, (0.0, 1.0), 8, False, "train"),
    ("opencv/building", _CV + "building.jpg", "Apache-2.0 AND BSD-3-Clause (opencv-doc samples)",
     0.75, 0.85, (0.0, 1.0), 20, False, "train"),
    ("mate/Storm", _BG + "mate/nature/Storm.jpg", "GPL-2+ (mate-backgrounds)",
     0.62, 0.66, (0.0, 1.0), 28, False, "val"),
    ("lomiri/life", _BG + "life_by_Aitzol_Berasategi.jpg",
     "CC-BY-4.0, Aitzol Berasategi 2018 (lomiri-wallpapers-16.04)", 0.45, 0.55, (0.0, 1.0), 15, False, "val"),
    ("plasma/Path", _KDE % "Path", "GPL-2+ (plasma-workspace-wallpapers)",
     0.50, 0.53, (0.2, 0.8), 28, False, "test"),
    ("opencv/leuvenA", _CV + "leuvenA.jpg", "Apache-2.0 AND BSD-3-Clause (opencv-doc samples)",
     0.55, 0.6, (0.1, 0.9), 28, False, "test"),
    ("lomiri/sunset", _BG + "sunset_by_Aitzol_Berasategi.jpg",
     "CC-BY-4.0, Aitzol Berasategi 2018 (lomiri-wallpapers-16.04)", 0.53, 0.57, (0.0, 1.0), 28, False, "test"),
]
# Where feet can stand, for the photos whose ground is no band of rows (figure 3 on): an outline in
# fractions of the photo (x, y), traced by hand. On the facades' street the cobbles narrow toward the
# vanishing point and a low wall and pillars fill the right; the rule of rows and x range above put
# far users on walls. On the sunset hill the stone table would hold them.
GROUND_OUTLINES = {
    "opencv/leuvenA": ((0.0, 0.72), (0.15, 0.70), (0.26, 0.68), (0.30, 0.64), (0.36, 0.64), (0.40, 0.67),
                       (0.50, 0.68), (0.555, 0.72), (0.56, 0.80), (0.70, 0.82), (0.73, 0.85), (0.95, 0.98),
                       (1.0, 0.99), (1.0, 1.0), (0.0, 1.0)),
    "lomiri/sunset": ((0.0, 0.57), (1.0, 0.57), (1.0, 1.0), (0.80, 1.0), (0.80, 0.74), (0.92, 0.72),
                      (0.92, 0.66), (0.63, 0.65), (0.63, 0.72), (0.69, 0.74), (0.69, 1.0), (0.0, 1.0)),
}

# Clutter textures for the procedural scenes of the train split: macro photographs (leaves, bark,
# bamboo, flowers, brushes, wood) that are no scene to stand a person in, but carry the clutter that
# two of the three test photos put behind the person (a forest's trunks, brick facades: 64.0% and
# 68.1% against 82.0% on the open sunset for the one-locator pair) and the procedural scenes lack. They become a
# far billboard (a forest edge, a hedge, a facade) outdoors and murals on the walls indoors. Only
# the train split uses them, so val and test render as before. id, path, licence.
_EDJ = "/usr/share/enlightenment/data/backgrounds/%s.edj"
_MATE = _BG + "mate/nature/%s.jpg"
CLUTTER = [
    ("e/Bamboo", _EDJ % "Bamboo", "BSD-2-Clause (enlightenment-data)"),
    ("e/Green-Maple", _EDJ % "Green-Maple", "BSD-2-Clause (enlightenment-data)"),
    ("e/Red-Maple", _EDJ % "Red-Maple", "BSD-2-Clause (enlightenment-data)"),
    ("e/Lichen-Branches", _EDJ % "Lichen-Branches", "BSD-2-Clause (enlightenment-data)"),
    ("e/Spruce-Needles", _EDJ % "Spruce-Needles", "BSD-2-Clause (enlightenment-data)"),
    ("e/Snow-Trees", _EDJ % "Snow-Trees", "BSD-2-Clause (enlightenment-data)"),
    ("e/Sea-of-Lanterns", _EDJ % "Sea-of-Lanterns", "BSD-2-Clause (enlightenment-data)"),
    ("e/White-Flower", _EDJ % "White-Flower", "BSD-2-Clause (enlightenment-data)"),
    ("e/Yellow-Flower", _EDJ % "Yellow-Flower", "BSD-2-Clause (enlightenment-data)"),
    ("lomiri/Dragonfly", _BG + "Dragonfly_by_Bolly.jpg", "CC-BY-SA-4.0, Bolly (lomiri-wallpapers-16.04)"),
    ("lomiri/Picture_1A", _BG + "Picture_1A_by_freespace.jpg", "CC-BY-SA-4.0, freespace (lomiri-wallpapers-16.04)"),
    ("lomiri/seeding", _BG + "seeding_by_Clements_Engelhardt.jpg",
     "CC-BY-SA-4.0, Clements Engelhardt (lomiri-wallpapers-16.04)"),
    ("lomiri/friends", _BG + "friends_by_Aitzol_Berasategi.jpg", "CC-BY-4.0, Aitzol Berasategi (lomiri-wallpapers-16.04)"),
    ("mate/Blinds", _MATE % "Blinds", "GPL-2+ (mate-backgrounds)"),
    ("mate/Garden", _MATE % "Garden", "GPL-2+ (mate-backgrounds)"),
    ("mate/GreenMeadow", _MATE % "GreenMeadow", "GPL-2+ (mate-backgrounds)"),
    ("mate/LadyBird", _MATE % "LadyBird", "GPL-2+ (mate-backgrounds)"),
    ("mate/Wood", _MATE % "Wood", "GPL-2+ (mate-backgrounds)"),
    ("mate/Dune", _MATE % "Dune", "GPL-2+ (mate-backgrounds)"),
]
CLUTTER_FRACTION = 0.0  # default share of the train split's procedural scenes (generate.py --clutter-fraction): off until shown to help
_MAX_CLUTTER_W = 1024   # textures seen at a distance: a smaller copy keeps memory and decode time down

SPLITS = ("train", "val", "test")
# Procedural backdrop ids are integers; their residue picks the split (70/15/15).
_PROC_SPLIT = {r: ("train" if r < 14 else "val" if r < 17 else "test") for r in range(20)}
_MAX_PHOTO_W = 2560


def photos_for(split):
    return [p for p in PHOTOS if p[8] == split and os.path.exists(p[1])]


def clutter_for(split):
    return [c for c in CLUTTER if os.path.exists(c[1])] if split == "train" else []


def read_edj_photo(path):
    """The largest JPEG embedded in an Enlightenment theme file (.edj, an Eet archive that stores its
    photos as plain JPEG streams): scanned for JPEG start/end markers and decoded by OpenCV."""
    with open(path, "rb") as f:
        data = f.read()
    best, start = None, data.find(b"\xff\xd8\xff")
    while start >= 0:
        end, image = data.find(b"\xff\xd9", start), None
        while end >= 0 and image is None:  # an end marker inside a thumbnail: try the next one
            image = cv2.imdecode(np.frombuffer(data[start:end + 2], np.uint8), cv2.IMREAD_COLOR)
            if image is None:
                end = data.find(b"\xff\xd9", end + 2)
        if image is None:
            break
        if best is None or image.size > best.size:
            best = image
        start = data.find(b"\xff\xd8\xff", end + 2)
    return best


_TEXTURES = {}


def clutter_texture(entry):
    """Mip pyramid (float32 linear RGB, level 0 at most _MAX_CLUTTER_W wide) of a CLUTTER entry, decoded
    once per process."""
    pyramid = _TEXTURES.get(entry[1])
    if pyramid is None:
        raw = read_edj_photo(entry[1]) if entry[1].endswith(".edj") else cv2.imread(entry[1], cv2.IMREAD_COLOR)
        if raw is None:
            raise FileNotFoundError("clutter texture %s could not be read (install the synth packages: "
                                    "URGR_DEPS_SYNTH=1 scripts/install_deps.sh)" % entry[1])
        if raw.shape[1] > _MAX_CLUTTER_W:
            k = _MAX_CLUTTER_W / raw.shape[1]
            raw = cv2.resize(raw, (_MAX_CLUTTER_W, int(round(raw.shape[0] * k))), interpolation=cv2.INTER_AREA)
        level = np.power(raw[..., ::-1].astype(np.float32) / 255.0, 2.2)
        pyramid = [level]
        while min(level.shape[:2]) > 16:
            level = cv2.pyrDown(level)
            pyramid.append(level)
        _TEXTURES[entry[1]] = pyramid
    return pyramid


def sample_texture(pyramid, tx, ty, texels_per_pixel):
    """Bilinear samples at texel coordinates (tx, ty) of level 0, mirror-tiled, from the pyramid level
    whose texels are about one image pixel (no aliasing shimmer at a distance)."""
    level = int(np.clip(np.floor(np.log2(max(texels_per_pixel, 1.0))), 0, len(pyramid) - 1))
    img = pyramid[level]
    k = 0.5 ** level
    h, w = img.shape[:2]
    x = w - np.abs(np.mod(tx * k, 2 * w) - w)  # mirror repeat: 0..w, then back to 0
    y = h - np.abs(np.mod(ty * k, 2 * h) - h)
    n = x.size
    cols = 1024  # remap wants maps under 32767 a side: lay the samples out in rows of 1024
    pad = (-n) % cols
    x = np.pad(np.minimum(x, w - 1.001).astype(np.float32).ravel(), (0, pad)).reshape(-1, cols)
    y = np.pad(np.minimum(y, h - 1.001).astype(np.float32).ravel(), (0, pad)).reshape(-1, cols)
    return cv2.remap(img, x, y, cv2.INTER_LINEAR).reshape(-1, 3)[:n]


def procedural_split(proc_id):
    return _PROC_SPLIT[proc_id % 20]


class PhotoCache:
    def __init__(self):
        self._img = {}

    def get(self, path):
        im = self._img.get(path)
        if im is None:
            raw = cv2.imread(path, cv2.IMREAD_COLOR)
            if raw is None:
                raise FileNotFoundError("background photo %s could not be read (install the synth "
                                        "packages: URGR_DEPS_SYNTH=1 scripts/install_deps.sh)" % path)
            if raw.shape[1] > _MAX_PHOTO_W:
                k = _MAX_PHOTO_W / raw.shape[1]
                raw = cv2.resize(raw, (_MAX_PHOTO_W, int(round(raw.shape[0] * k))), interpolation=cv2.INTER_AREA)
            # A half-size copy keeps the area-average resize of wide windows cheap.
            im = (raw, cv2.resize(raw, (raw.shape[1] // 2, raw.shape[0] // 2), interpolation=cv2.INTER_AREA))
            self._img[path] = im
        return im


class PhotoBackdrop:
    """A 4:3 window of a photo mapped onto the camera image; k photo pixels per image pixel."""

    def __init__(self, entry, img, rng, cam_w, cam_h, fy, cy, pitch_range, ground_outline=False):
        """ground_outline: feet stand inside the photo's GROUND_OUTLINES entry where it has one."""
        self.entry = entry
        self.id, self.path, self.licence, self.hz, self.ground, self.xr, self.max_d, self.indoor, _ = entry
        self.xr = tuple(self.xr)
        self.img, self.half = img
        ph, pw = self.img.shape[:2]
        # A mirrored photo is as valid a scene (horizon and ground unchanged): twice the backdrops.
        self.flip = bool(rng.random() < 0.5)
        if self.flip:
            self.xr = (1.0 - self.xr[1], 1.0 - self.xr[0])
        self.tone = (rng.uniform(0.8, 1.15) * rng.uniform(0.95, 1.05, 3)).astype(np.float32)
        k_max = min(pw / cam_w, ph / cam_h)
        self.k = float(rng.uniform(0.45, 1.0) * k_max)
        self.x0 = float(rng.uniform(0, pw - cam_w * self.k))
        hz_px = self.hz * ph
        # Place the crop so the photo's horizon falls where a camera pitched within pitch_range puts it.
        lo = hz_px - (cy + fy * math.tan(pitch_range[1])) * self.k
        hi = hz_px - (cy + fy * math.tan(pitch_range[0])) * self.k
        lo, hi = max(lo, 0.0), min(hi, ph - cam_h * self.k)
        self.y0 = float(rng.uniform(lo, hi)) if hi > lo else float(np.clip(0.5 * (lo + hi), 0, ph - cam_h * self.k))
        self.pitch = math.atan(((hz_px - self.y0) / self.k - cy) / fy)
        outline = GROUND_OUTLINES.get(self.id) if ground_outline else None
        self.outline = None
        if outline is not None:  # in camera pixels of this crop (mirrored with the photo)
            o = np.array(outline, dtype=np.float64)
            if self.flip:
                o[:, 0] = 1.0 - o[:, 0]
            self.outline = np.stack([(o[:, 0] * pw - self.x0) / self.k, (o[:, 1] * ph - self.y0) / self.k], 1)

    def ground_rows(self):
        """Image rows (in camera pixels) of the photo's horizon and first standable ground row."""
        ph = self.img.shape[0]
        return (self.hz * ph - self.y0) / self.k, (self.ground * ph - self.y0) / self.k

    def usable_x(self):
        pw = self.img.shape[1]
        return ((self.xr[0] * pw - self.x0) / self.k, (self.xr[1] * pw - self.x0) / self.k)

    def standable_spans(self, v):
        """The (u0, u1) camera-pixel intervals of image row v where feet can stand, left to right: the
        outline's inside on that row, or the usable x range where the photo has no outline (rows above the
        first standable ground row hold none)."""
        if self.outline is None:
            return [self.usable_x()] if v >= self.ground_rows()[1] else []
        a, b = self.outline, np.roll(self.outline, -1, axis=0)
        cross = (a[:, 1] <= v) != (b[:, 1] <= v)  # edges the row crosses (half-open: vertices counted once)
        t = (v - a[cross, 1]) / (b[cross, 1] - a[cross, 1])
        xs = np.sort(a[cross, 0] + t * (b[cross, 0] - a[cross, 0]))
        return [(float(xs[i]), float(xs[i + 1])) for i in range(0, len(xs) - 1, 2)]

    def render(self, x, y, w, h, out_w, out_h):
        """sRGB float image of image-pixel rectangle (x, y, w, h) resampled to out_w x out_h."""
        sx, sy = self.k * w / out_w, self.k * h / out_h
        px0, py0 = self.x0 + self.k * x, self.y0 + self.k * y
        if self.flip:  # x0 is in mirrored-photo coordinates: read the mirror region, flip the result
            px0 = self.img.shape[1] - (px0 + self.k * w)
        src = self.img
        if sx > 1.2 or sy > 1.2:
            # Shrinking: area-average the covering window (sub-pixel offset of under one photo pixel).
            f = 1.0
            if sx > 2.4 and sy > 2.4:
                src, f = self.half, 0.5
            X0, Y0 = int(round(px0 * f)), int(round(py0 * f))
            X1, Y1 = int(round((px0 + self.k * w) * f)), int(round((py0 + self.k * h) * f))
            X0, Y0 = max(0, min(X0, src.shape[1] - 2)), max(0, min(Y0, src.shape[0] - 2))
            X1, Y1 = max(X0 + 1, min(X1, src.shape[1])), max(Y0 + 1, min(Y1, src.shape[0]))
            out = cv2.resize(src[Y0:Y1, X0:X1], (out_w, out_h), interpolation=cv2.INTER_AREA)
        else:
            M = np.array([[sx, 0, px0 + 0.5 * sx - 0.5], [0, sy, py0 + 0.5 * sy - 0.5]], dtype=np.float64)
            out = cv2.warpAffine(src, M, (out_w, out_h), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                 borderMode=cv2.BORDER_REFLECT)
        if self.flip:
            out = out[:, ::-1]
        return np.clip(out[..., ::-1].astype(np.float32) * (self.tone / 255.0), 0, 1)

    def stats(self):
        """Mean linear colour of the sky part and of the ground part of the crop (for light matching)."""
        sm = cv2.resize(self.render(0, 0, 640, 480, 64, 48), (64, 48))
        lin = np.power(sm, 2.2)
        hr, _ = self.ground_rows()
        r = int(np.clip(hr / 10, 4, 44))
        return lin[:r].reshape(-1, 3).mean(0), lin[r:].reshape(-1, 3).mean(0), float(lin.mean())


# ----------------------------------------------------------------------------------------------------
# Procedural scenes

def _hash2(i, j, seed):
    v = np.sin(i * 127.1 + j * 311.7 + seed * 74.7) * 43758.5453
    return v - np.floor(v)


def value_noise(u, v, seed):
    iu, iv = np.floor(u), np.floor(v)
    fu, fv = u - iu, v - iv
    fu, fv = fu * fu * (3 - 2 * fu), fv * fv * (3 - 2 * fv)
    a, b = _hash2(iu, iv, seed), _hash2(iu + 1, iv, seed)
    c, d = _hash2(iu, iv + 1, seed), _hash2(iu + 1, iv + 1, seed)
    return (a * (1 - fu) + b * fu) * (1 - fv) + (c * (1 - fu) + d * fu) * fv


def _palette(rng, kind):
    if kind == "wall":
        base = rng.choice([(0.92, 0.9, 0.85), (0.85, 0.82, 0.75), (0.7, 0.75, 0.78), (0.8, 0.7, 0.6),
                           (0.55, 0.6, 0.55), (0.9, 0.88, 0.8), (0.6, 0.62, 0.66)])
    elif kind == "floor":
        base = rng.choice([(0.55, 0.38, 0.22), (0.7, 0.55, 0.38), (0.5, 0.5, 0.5), (0.3, 0.3, 0.32),
                           (0.75, 0.72, 0.66), (0.6, 0.45, 0.3), (0.35, 0.45, 0.55), (0.7, 0.5, 0.3)])
    elif kind == "grass":
        base = rng.choice([(0.28, 0.42, 0.16), (0.35, 0.45, 0.2), (0.45, 0.48, 0.25), (0.55, 0.5, 0.35)])
    elif kind == "asphalt":
        base = rng.choice([(0.3, 0.3, 0.3), (0.4, 0.4, 0.38), (0.22, 0.22, 0.23)])
    else:
        base = rng.choice([(0.76, 0.68, 0.52), (0.62, 0.55, 0.45), (0.55, 0.5, 0.48)])
    return np.clip(np.array(base) * rng.uniform(0.85, 1.12, 3), 0, 1)


class ProceduralBackdrop:
    """An indoor room (floor, walls, ceiling, windows, doors, lights, furniture boxes) or an outdoor
    ground (grass, asphalt, gravel) under a sky with a distant tree or building line.  Geometry is exact,
    so the horizon, the ground and shadows agree with the camera by construction."""

    def __init__(self, proc_id, min_depth, clutter_fraction=0.0):
        rng = np.random.default_rng(proc_id * 7919 + 17)
        self.id = "procedural/%s/%d" % ("room" if rng.random() < 0.55 else "outdoor", proc_id)
        self.indoor = "/room/" in self.id
        self.licence = "generated (urgr training/synth)"
        self.seed = int(proc_id % 997)
        self.max_d = 28
        if self.indoor:
            self.depth = float(max(min_depth + rng.uniform(1.0, 12.0), rng.uniform(5, 14)))
            self.half_w = float(rng.uniform(2.0, 4.0) + self.depth * rng.uniform(0.05, 0.5))
            self.ceiling = float(rng.uniform(2.5, 3.2) + (rng.uniform(0, 6) if self.depth > 15 else 0))
            self.x_shift = float(rng.uniform(-0.4, 0.4) * self.half_w)
            self.floor_kind = rng.choice(["planks", "tiles", "carpet", "concrete", "gym"])
            self.floor_col = _palette(rng, "floor")
            self.floor_col2 = np.clip(self.floor_col * rng.uniform(0.6, 1.3, 3), 0, 1)
            self.wall_cols = [_palette(rng, "wall") for _ in range(3)]
            self.ceiling_col = np.clip(np.array([0.92, 0.92, 0.9]) * rng.uniform(0.85, 1.0), 0, 1)
            self.tile = float(rng.uniform(0.25, 0.7))
            self.plank = float(rng.uniform(0.1, 0.22))
            self.windows = rng.random() < 0.6
            self.win_w, self.win_gap = float(rng.uniform(0.8, 2.0)), float(rng.uniform(1.0, 3.0))
            self.lamp_grid = float(rng.uniform(2.0, 4.0))
            self.boxes = []
            for _ in range(int(rng.integers(2, 9))):
                side = rng.choice([-1, 1, 0])
                ex = np.array([rng.uniform(0.2, 1.2), rng.uniform(0.2, 0.5), rng.uniform(0.2, 1.0)])
                if side == 0:
                    c = [rng.uniform(-self.half_w, self.half_w) + self.x_shift, self.depth - ex[1] - 0.01, ex[2]]
                else:
                    ex = ex[[1, 0, 2]]
                    c = [self.x_shift + side * (self.half_w - ex[0] - 0.01), rng.uniform(1.0, self.depth), ex[2]]
                col = np.clip(rng.uniform(0.1, 0.85) * rng.uniform(0.7, 1.2, 3), 0, 1)
                self.boxes.append((np.array(c, dtype=np.float64), np.array(ex), col))
        else:
            self.ground_kind = rng.choice(["grass", "asphalt", "gravel"], p=[0.5, 0.3, 0.2])
            self.ground_col = _palette(rng, self.ground_kind)
            self.ground_col2 = np.clip(self.ground_col * rng.uniform(0.6, 1.25, 3), 0, 1)
            self.sky_top = np.array(rng.choice([(0.25, 0.45, 0.8), (0.45, 0.6, 0.85), (0.6, 0.65, 0.7),
                                                (0.75, 0.75, 0.78), (0.35, 0.4, 0.55)]))
            self.sky_hz = np.clip(self.sky_top * 0.4 + rng.uniform(0.45, 0.65), 0, 1)
            self.far_kind = rng.choice(["trees", "buildings", "hills"])
            self.far_col = np.array(rng.choice([(0.12, 0.2, 0.1), (0.25, 0.3, 0.22), (0.45, 0.42, 0.4),
                                                (0.6, 0.58, 0.55), (0.35, 0.38, 0.45)]))
            self.far_height = float(rng.uniform(0.02, 0.12))
            self.lane = self.ground_kind == "asphalt" and rng.random() < 0.6
        # Clutter (train split only) from a generator of its own, so every other draw above is what it
        # was before clutter existed.
        self.clutter = None
        textures = clutter_for(procedural_split(proc_id))
        crng = np.random.default_rng(proc_id * 7919 + 29)
        if textures and crng.random() < clutter_fraction:
            entry = textures[int(crng.integers(0, len(textures)))]
            if self.indoor:
                # Murals / wallpaper: each wall textured or not; metres per texture width.
                walls = [bool(crng.random() < p) for p in (0.8, 0.45, 0.45)]
                self.clutter = {"entry": entry, "walls": walls, "width_m": float(crng.uniform(2.0, 8.0)),
                                "offset": crng.uniform(0, 1000, 2), "gain": float(crng.uniform(0.7, 1.1))}
            else:
                # A far billboard across the view: a forest edge, a hedge, a facade.
                self.clutter = {"entry": entry, "distance": float(max(min_depth + crng.uniform(3.0, 20.0),
                                                                      crng.uniform(12.0, 60.0))),
                                "height": float(crng.uniform(2.5, 18.0)), "width_m": float(crng.uniform(8.0, 40.0)),
                                "offset": crng.uniform(0, 1000, 2), "gain": float(crng.uniform(0.6, 1.1))}
        self.clutter_label = None if self.clutter is None else {"id": self.clutter["entry"][0],
                                                                "licence": self.clutter["entry"][2]}

    def stats(self):
        if self.indoor:
            w = np.power(np.mean(self.wall_cols, axis=0), 2.2) * 0.8
            return w, np.power(self.floor_col, 2.2) * 0.8, float(np.mean(w))
        return np.power(self.sky_top, 2.2), np.power(self.ground_col, 2.2), float(np.mean(np.power(self.sky_hz, 2.2)))

    def render(self, cam, light):
        """sRGB float image of the backdrop through `cam` (any intrinsics: the same call draws the
        webcam frame and the zoomed pair)."""
        dx, dy, dz = cam.ray_dirs(0, 0, cam.width, cam.height, 1)
        R = cam.R
        wx = dx * R[0, 0] + dy * R[1, 0] + dz * R[2, 0]
        wy = dx * R[0, 1] + dy * R[1, 1] + dz * R[2, 1]
        wz = dx * R[0, 2] + dy * R[1, 2] + dz * R[2, 2]
        footprint_k = 1.0 / cam.fx  # metres per pixel per metre of range
        if self.indoor:
            img = self._room(cam, wx, wy, wz, light, footprint_k, (dx, dy, dz))
        else:
            img = self._outdoor(cam, wx, wy, wz, light, footprint_k)
        return np.power(np.clip(img, 0, 1), 1 / 2.2).astype(np.float32)

    # -- indoor
    def _room(self, cam, wx, wy, wz, light, fk, cam_dirs):
        dx_c, dy_c, dz_c = cam_dirs
        h = cam.height_m
        big = np.float32(1e9)
        with np.errstate(divide="ignore", invalid="ignore"):
            t_floor = np.where(wz < -1e-6, -h / wz, big)
            t_ceil = np.where(wz > 1e-6, (self.ceiling - h) / wz, big)
            t_back = np.where(wy > 1e-6, self.depth / wy, big)
            t_r = np.where(wx > 1e-6, (self.x_shift + self.half_w) / wx, big)
            t_l = np.where(wx < -1e-6, (self.x_shift - self.half_w) / wx, big)
        ts = np.stack([t_floor, t_ceil, t_back, t_r, t_l])
        surf = np.argmin(ts, axis=0)
        t = np.min(ts, axis=0)
        px, py, pz = wx * t, wy * t, h + wz * t
        foot = t * fk
        out = np.zeros(wx.shape + (3,), dtype=np.float32)
        lin = lambda c: np.power(np.asarray(c, dtype=np.float32), 2.2)
        # Floor.
        m = surf == 0
        u, v, fp = px[m], py[m], foot[m]
        if self.floor_kind == "planks":
            row = np.floor(u / self.plank)
            tone = _hash2(row, np.floor(v / 1.3 + _hash2(row, 0, self.seed) * 5), self.seed)
            seam = (np.abs((u / self.plank) % 1 - 0.5) > 0.47).astype(np.float32)
            grain = value_noise(u * 30, v * 2, self.seed) - 0.5
            fade = np.clip(1 - fp / self.plank * 2, 0, 1)
            f = 1 + fade * (0.25 * (tone - 0.5) + 0.15 * grain - 0.35 * seam)
        elif self.floor_kind == "tiles":
            g = ((np.abs((u / self.tile) % 1 - 0.5) > 0.47) | (np.abs((v / self.tile) % 1 - 0.5) > 0.47))
            tone = _hash2(np.floor(u / self.tile), np.floor(v / self.tile), self.seed)
            fade = np.clip(1 - fp / self.tile * 3, 0, 1)
            f = 1 + fade * (0.1 * (tone - 0.5) - 0.4 * g)
        elif self.floor_kind == "gym":
            line = (np.abs(u - 1.5) < 0.04) | (np.abs(v - self.depth * 0.5) < 0.04)
            f = 1 + 0.06 * (value_noise(u * 3, v * 3, self.seed) - 0.5) + 0.6 * line * np.clip(1 - fp / 0.08, 0, 1)
        else:
            n = value_noise(u * 2.5, v * 2.5, self.seed) - 0.5
            fine = value_noise(u * 25, v * 25, self.seed + 1) - 0.5
            f = 1 + 0.25 * n + 0.2 * fine * np.clip(1 - fp * 25, 0, 1)
        col = lin(self.floor_col)[None] * f[:, None]
        mix = (value_noise(u * 0.7, v * 0.7, self.seed + 3) > 0.65).astype(np.float32)[:, None] * 0.3
        col = col * (1 - mix) + lin(self.floor_col2)[None] * mix
        out[m] = col * self._room_light(light, np.array([0, 0, 1.0]), u, v, 0.0 * u)[:, None]
        # Ceiling with lamp panels.
        m = surf == 1
        u, v = px[m], py[m]
        lamp = (np.abs((u / self.lamp_grid) % 1 - 0.5) < 0.12) & (np.abs((v / self.lamp_grid) % 1 - 0.5) < 0.2)
        # Ceiling and lamps scale with the room's light (a dim room has dim lamps); 0.5 = a normal room.
        out[m] = lin(self.ceiling_col)[None] * (0.55 + 2.5 * lamp[:, None]) * (self._room_ambient(light) / 0.5)
        # Walls (back = 2, right = 3, left = 4).
        for sidx, normal in ((2, np.array([0, -1.0, 0])), (3, np.array([-1.0, 0, 0])), (4, np.array([1.0, 0, 0]))):
            m = surf == sidx
            if not m.any():
                continue
            along = px[m] if sidx == 2 else py[m]
            z = pz[m]
            base = lin(self.wall_cols[sidx - 2])[None] * (1 + 0.04 * (value_noise(along * 2, z * 2, self.seed) - 0.5))[:, None]
            col = np.broadcast_to(base, (len(z), 3)).copy()
            if self.clutter is not None and self.clutter["walls"][sidx - 2]:
                col = self._clutter_colour(along, self.ceiling - z, foot[m], sidx)
            skirting = z < 0.1
            col[skirting] *= 0.45
            if self.windows and sidx != 2:
                cell = (along + 0.3) / (self.win_w + self.win_gap)
                win = (cell % 1 < self.win_w / (self.win_w + self.win_gap)) & (z > 0.9) & (z < min(2.2, self.ceiling - 0.3))
                frame = win & ((np.abs(z - 1.55) < 0.03) | ((cell * (self.win_w + self.win_gap)) % 1 < 0.04))
                col[win] = lin([0.85, 0.9, 0.95]) * (0.9 + 0.2 * (value_noise(along[win], z[win] * 3, 5) - 0.5))[:, None]
                col[frame] = lin([0.9, 0.9, 0.9]) * 0.6
            else:
                doorc = (along - self.seed % 5) / 6.0
                door = (doorc % 1 < 0.15) & (z < 2.1)
                col[door] = col[door] * 0.55 + lin(self.floor_col)[None] * 0.3
            col *= self._room_light(light, normal, px[m], py[m], z)[:, None]
            out[m] = col
        # Furniture boxes, each intersected only inside its projected rectangle.
        from .render import _screen_rect
        tb = np.full(wx.shape, np.inf, dtype=np.float32)
        for c, e, colr in self.boxes:
            r = _screen_rect(c - e, c + e, cam)
            if r is None:
                continue
            a0, b0 = max(0, int(r[0])), max(0, int(r[1]))
            a1, b1 = min(cam.width, int(math.ceil(r[2])) + 1), min(cam.height, int(math.ceil(r[3])) + 1)
            if a1 <= a0 or b1 <= b0:
                continue
            sl = (slice(b0, b1), slice(a0, a1))
            cc = cam.world_to_cam(c)
            tk, nxk, nyk, nzk = P.box(0.0, 0.0, 0.0, dx_c[sl], dy_c[sl], dz_c[sl], cc, cam.R, e)
            closer = tk < np.minimum(tb[sl], t[sl])
            if closer.any():
                nw_z = nxk * cam.R[0, 2] + nyk * cam.R[1, 2] + nzk * cam.R[2, 2]
                sh = 0.5 + 0.35 * nw_z + 0.15 * np.abs(nxk)
                o = out[sl]
                o[closer] = (lin(colr)[None] * sh[closer][:, None]) * self._room_ambient(light)
                tb[sl] = np.where(closer, tk, tb[sl])
        return out

    def _room_ambient(self, light):
        return float(np.mean(light.sky) + np.mean(light.ground)) * 0.9 + 0.15 * float(np.mean(light.sun))

    def _room_light(self, light, normal, x, y, z):
        # Ambient plus the key lamp; corners darker (cheap ambient occlusion).
        amb = self._room_ambient(light)
        key = float(np.mean(light.sun)) * max(float(normal @ light.direction), 0.0) * 0.5
        d_edge = np.minimum.reduce([np.abs(x - self.x_shift - self.half_w), np.abs(x - self.x_shift + self.half_w),
                                    np.abs(y - self.depth), z + 0.0, np.abs(self.ceiling - z)])
        ao = 1 - 0.35 * np.exp(-d_edge / 0.35) if normal[2] < 0.5 else 1 - 0.3 * np.exp(
            -np.minimum.reduce([np.abs(x - self.x_shift - self.half_w), np.abs(x - self.x_shift + self.half_w),
                                np.abs(y - self.depth)]) / 0.4)
        return ((amb + key) * ao).astype(np.float32)

    # -- outdoor
    def _outdoor(self, cam, wx, wy, wz, light, fk):
        h = cam.height_m
        out = np.zeros(wx.shape + (3,), dtype=np.float32)
        lin = lambda c: np.power(np.asarray(c, dtype=np.float32), 2.2)
        ground = wz < -1e-5
        with np.errstate(divide="ignore"):
            t = np.where(ground, -h / np.minimum(wz, -1e-5), 0)
        u, v = (wx * t)[ground], (wy * t)[ground]
        fp = (t * fk)[ground]
        n1 = value_noise(u * 0.4, v * 0.4, self.seed) - 0.5
        n2 = value_noise(u * 3, v * 3, self.seed + 1) - 0.5
        n3 = value_noise(u * 20, v * 20, self.seed + 2) - 0.5
        f = 1 + 0.35 * n1 + 0.25 * n2 * np.clip(1 - fp * 3, 0, 1) + 0.3 * n3 * np.clip(1 - fp * 20, 0, 1)
        mix = np.clip((value_noise(u * 0.15, v * 0.15, self.seed + 4) - 0.45) * 3, 0, 1)[:, None]
        col = (lin(self.ground_col)[None] * (1 - mix) + lin(self.ground_col2)[None] * mix) * f[:, None]
        if self.lane:
            line = (np.abs(u - 2.0) < 0.06) & ((v % 6) < 3)
            col[line] = lin([0.85, 0.85, 0.8]) * np.clip(1 - fp[line] / 0.12, 0.2, 1)[:, None]
        sun_k = float(np.mean(light.sun)) * max(float(light.direction[2]), 0)
        out[ground] = col * (float(np.mean(light.sky)) * 1.1 + sun_k)
        sky = ~ground
        el = np.arcsin(np.clip(wz[sky], -1, 1))
        az = np.arctan2(wx[sky], wy[sky])
        g = np.clip(el / 0.6, 0, 1)[:, None]
        skyc = lin(self.sky_hz)[None] * (1 - g) + lin(self.sky_top)[None] * g
        cloud = np.clip((value_noise(az * 6, el * 25, self.seed + 7) - 0.55) * 3, 0, 1)[:, None]
        skyc = skyc * (1 - cloud * 0.7) + lin([0.92, 0.92, 0.93])[None] * cloud * 0.7
        if self.far_kind == "trees":
            prof = self.far_height * (0.6 + 0.8 * value_noise(az * 30, 0, self.seed))
            tex = 0.75 + 0.5 * value_noise(az * 400, el * 400, self.seed + 9)
        elif self.far_kind == "buildings":
            blk = np.floor(az * 12)
            prof = self.far_height * (0.3 + 1.4 * _hash2(blk, 1, self.seed))
            tex = 0.8 + 0.4 * ((np.floor(az * 500) % 2) * (np.floor(el * 600) % 2))
        else:
            prof = self.far_height * (0.4 + 0.6 * value_noise(az * 4, 0, self.seed))
            tex = 0.9 + 0.2 * value_noise(az * 50, el * 50, self.seed + 9)
        farm = el < prof
        skyc[farm] = lin(self.far_col)[None] * tex[farm][:, None]
        out[sky] = skyc * (float(np.mean(light.sky)) * 1.6 + 0.2 * sun_k)
        if self.clutter is not None:
            # The billboard: the plane y = distance from the ground up to its height, in front of the
            # sky and of the ground beyond it.
            c = self.clutter
            with np.errstate(divide="ignore", invalid="ignore"):
                tb = np.where(wy > 1e-6, c["distance"] / wy, np.inf)
            zb = h + wz * tb
            hit = np.isfinite(tb) & (zb >= 0) & (zb < c["height"]) & (~ground | (t > tb))
            if hit.any():
                col = self._clutter_colour((wx * tb)[hit], c["height"] - zb[hit], (tb * fk)[hit], 0)
                out[hit] = col * (float(np.mean(light.sky)) * 1.1 + 0.6 * sun_k)
        return out

    def _clutter_colour(self, along, down, footprint, surface):
        """Linear RGB of the clutter texture at (metres along the surface, metres down from its top)."""
        c = self.clutter
        pyramid = clutter_texture(c["entry"])
        texels_per_m = pyramid[0].shape[1] / c["width_m"]
        off = c["offset"] + 137.0 * surface  # each wall its own part of the texture
        texels_per_pixel = float(np.median(footprint)) * texels_per_m
        return sample_texture(pyramid, along * texels_per_m + off[0], down * texels_per_m + off[1],
                              texels_per_pixel) * c["gain"]
