"""Datasets of the hand stage (hand_models.py; training/README.md 'Hand stage').
- HandLocatorDataset: the person crop (the crop rule, as GestureDataset) and the heat-map target:
  a Gaussian (sigma HEAT_SIGMA cells) at the gesturing hand's centre (`hand_box`, written by the
  synthetic generator) on the G x G grid laid over the crop region; no target for NONE or a hand
  outside the crop.
- HandClassifierDataset: the hand crop of the frame (crop.hand_rect / crop.crop_hand, the runtime's
  rule) around a centre per record - the locator's prediction (what the runtime sees) or, in
  training, half the time the true hand centre - jittered in training, plus the locator's features.
Both read a crop cache whose regions are wide enough for every hand crop (HAND_CACHE_JITTER)."""
import math

import cv2
import numpy as np
import torch

from . import GESTURES
from .crop import DEFAULT_A, crop_hand, crop_person, crop_rect, hand_rect
from .dataset import Augmenter, _SeededDataset
from .preprocess import to_tensor

HEAT_SIGMA = 0.8
# The crop cache's jitter bound for the hand stage: the cached region then reaches about 0.3 x the
# box height past the crop rectangle, which holds a hand crop (side 0.28 x box height, +-15% scale)
# centred anywhere in the crop rectangle, plus the centre jitter (clamped to CENTRE_JITTER_MAX).
HAND_CACHE_JITTER = 0.6
CENTRE_JITTER_MAX = 0.3


def hand_centre(record):
    box = record.get("hand_box")
    return None if not box else (box[0] + box[2] / 2.0, box[1] + box[3] / 2.0)


def heat_target(centre, rect, grid, flip):
    """(G*G target distribution, has_target) for a hand centre in frame pixels and the crop rect."""
    if centre is None:
        return torch.zeros(grid * grid), False
    x0, y0, w, h = rect
    u, v = (centre[0] - x0) / w * grid, (centre[1] - y0) / h * grid
    if not (0 <= u <= grid and 0 <= v <= grid):
        return torch.zeros(grid * grid), False
    if flip:
        u = grid - u
    cells = torch.arange(grid, dtype=torch.float32) + 0.5
    ys, xs = torch.meshgrid(cells, cells, indexing="ij")
    g = torch.exp(-((xs - u) ** 2 + (ys - v) ** 2) / (2 * HEAT_SIGMA ** 2)).flatten()
    return g / g.sum(), True


def centre_rule(window_radius):
    """The hand crop's centre rule as the checkpoints and the classifier sidecar's hand_crop block
    state it (the C++ HandClassifier reads it back): heat_peak_point with `window_radius`."""
    if isinstance(window_radius, bool) or not isinstance(window_radius, int) or window_radius < 0:
        raise ValueError(f"hand crop centre: window radius must be an integer >= 0, got {window_radius!r}")
    if window_radius == 0:
        return {"centre": "hand_locator_argmax"}
    return {"centre": "hand_locator_window_mean", "window_radius": window_radius}


def window_radius_of(hand_crop):
    """heat_peak_point's window radius of a hand_crop block (centre_rule's inverse); older checkpoints
    without a centre rule used the arg-max cell."""
    centre = hand_crop.get("centre", "hand_locator_argmax")
    if centre == "hand_locator_argmax":
        return 0
    radius = hand_crop.get("window_radius")
    if centre != "hand_locator_window_mean" or isinstance(radius, bool) or not isinstance(radius, int) or radius <= 0:
        raise ValueError(f"hand crop: unknown centre rule {centre!r} (window_radius {radius!r})")
    return radius


def mirror_average_of(hand_crop):
    """Whether the locator is read as the mean of its outputs on the person crop and on its mirror
    image (hand_crop.locator_mirror_average; hand_stage.locate, urgr::HandLocator::locate). Older
    checkpoints and sidecars without the key: no."""
    value = hand_crop.get("locator_mirror_average", False)
    if not isinstance(value, bool):
        raise ValueError(f"hand crop: locator_mirror_average must be true or false, got {value!r}")
    return value


def mirror_heatmap(heatmap, grid):
    """[B, G*G] heat maps of mirrored crops, mirrored back: column j <-> G-1-j (heat_target's flip)."""
    return heatmap.view(-1, grid, grid).flip(2).reshape(heatmap.shape[0], grid * grid)


def heat_argmax_point(heatmap, rect, grid):
    """The frame point of the arg-max cell (the runtime's rule: first max, cell centre)."""
    return heat_peak_point(heatmap, rect, grid, 0)


def heat_peak_point(heatmap, rect, grid, window_radius):
    """The frame point of the heat map's peak: the arg-max cell (first max) and, for window_radius
    r > 0, the softmax-weighted mean of the cell centres in the (2r+1)^2 window around it, clipped
    at the grid's edge (the sidecar's hand_crop.centre "hand_locator_window_mean"; C++
    urgr::HandLocator::locate). The cell centre alone is up to ~0.7 cell off; the window mean halves
    the median error on val (training/README.md 'Hand stage')."""
    k = int(torch.argmax(heatmap))
    row, col = divmod(k, grid)
    u, v = col + 0.5, row + 0.5
    if window_radius > 0:
        heat = heatmap.detach().double().view(grid, grid)
        r0, r1 = max(0, row - window_radius), min(grid, row + window_radius + 1)
        c0, c1 = max(0, col - window_radius), min(grid, col + window_radius + 1)
        weights = torch.exp(heat[r0:r1, c0:c1] - heat[row, col])  # softmax up to a factor that cancels
        ys = torch.arange(r0, r1, dtype=torch.float64) + 0.5
        xs = torch.arange(c0, c1, dtype=torch.float64) + 0.5
        total = float(weights.sum())
        u = float((weights.sum(0) * xs).sum()) / total
        v = float((weights.sum(1) * ys).sum()) / total
    x0, y0, w, h = rect
    return x0 + u / grid * w, y0 + v / grid * h


class _HandBase(_SeededDataset):
    def __init__(self, folder, split, size, a, augment, seed, records, cache_dir, cache_workers):
        super().__init__(seed)
        self.folder, self.size, self.a = folder, size, a
        self.records = self.select_records(folder, split, records)
        self.augment = Augmenter(augment)
        if cache_dir:
            self.use_cache(cache_dir, self.records, split, cache_workers)

    def use_cache(self, cache_dir, records, split, cache_workers):
        from .crop_cache import CropCache
        # Without hr_image and with target size 0: the hand stage reads no HQ-Net targets, so the cache
        # need not decode them, and the locator (person crop) and the classifier (hand crop) share it.
        frames_only = [{k: v for k, v in r.items() if k != "hr_image"} for r in records]
        self.cache = CropCache.open(cache_dir, self.folder, frames_only, f"hand-{split}", self.a, HAND_CACHE_JITTER,
                                    0, workers=cache_workers)
        self.cache.check(self.a, HAND_CACHE_JITTER)

    def __len__(self):
        return len(self.records)


class HandLocatorDataset(_HandBase):
    """Items: {'image', 'heat' (G*G), 'has_hand', 'rect' (the crop rectangle in frame pixels), 'label',
    'distance', 'index'}."""

    def __init__(self, folder, split, size, grid, a=DEFAULT_A, augment=False, seed=0, records=None, cache_dir=None,
                 cache_workers=2, interpolation="runtime"):
        super().__init__(folder, split, size, a, augment, seed, records, cache_dir, cache_workers)
        # "runtime" (what urgr::cropUser does) for training; "cubic" only for the SR ablation's bicubic row.
        self.grid, self.interpolation = grid, interpolation

    def __getitem__(self, index):
        record = self.records[index]
        rng = self.rng(index)
        image, origin, frame_size = self.frame(record)
        box = self.augment.jitter_box(record["person_box"], rng)
        crop = crop_person(image, box, self.size, self.size, self.a, self.interpolation, origin, frame_size)
        flip = self.augment.draw_flip(rng)
        if flip:
            crop = cv2.flip(crop, 1)
        crop = self.augment.photometric_jitter(crop, rng)
        rect = crop_rect(box, frame_size[0], frame_size[1], self.a)
        heat, has = heat_target(hand_centre(record), rect, self.grid, flip)
        return {"image": to_tensor(crop), "heat": heat, "has_hand": has, "rect": torch.tensor(rect, dtype=torch.float64),
                "label": GESTURES.index(record["gesture"]),
                "distance": float(record["distance_m"]), "index": index}


class HandClassifierDataset(_HandBase):
    """Items: {'hand', 'features', 'label', 'distance', 'index'}. `located` = (centres [N, 2] frame
    pixels, features [N, F]) from the locator on this split's unaugmented crops."""

    def __init__(self, folder, split, size, side_over_box_height, located, a=DEFAULT_A, augment=False, seed=0,
                 records=None, cache_dir=None, cache_workers=2, true_centre_fraction=0.5, centre_jitter=0.12,
                 scale_jitter=0.15, flip=True):
        super().__init__(folder, split, size, a, augment, seed, records, cache_dir, cache_workers)
        self.side, (self.centres, self.features) = side_over_box_height, located
        if len(self.centres) != len(self.records):
            raise ValueError(f"hand dataset: {len(self.centres)} located centres for {len(self.records)} records")
        self.true_centre_fraction, self.centre_jitter = true_centre_fraction, centre_jitter
        self.scale_jitter, self.flip = scale_jitter, flip

    def hand_square(self, index, rng, frame_size):
        record = self.records[index]
        box_h = float(record["person_box"][3])
        centre = tuple(float(v) for v in self.centres[index])
        scale = 1.0
        if self.augment.enabled:
            true = hand_centre(record)
            # A labelled hand past the frame's edge (an arm the frame cuts) is no crop to learn from.
            inside = true is not None and 0 <= true[0] < frame_size[0] and 0 <= true[1] < frame_size[1]
            if inside and rng.random() < self.true_centre_fraction:
                centre = true
            side = self.side * box_h
            dx, dy = np.clip(rng.normal(0, self.centre_jitter, 2), -CENTRE_JITTER_MAX, CENTRE_JITTER_MAX) * side
            centre = (centre[0] + dx, centre[1] + dy)
            scale = math.exp(rng.uniform(-self.scale_jitter, self.scale_jitter))
        return hand_rect(centre, box_h * scale, self.side)

    def __getitem__(self, index):
        record = self.records[index]
        rng = self.rng(index)
        image, origin, frame_size = self.frame(record)
        rect = self.hand_square(index, rng, frame_size)
        if self.cache is not None:  # keep the square inside the cached region (only a far jitter leaves it)
            rect = _shift_into(rect, origin, image.shape, frame_size)
        hand = crop_hand(image, rect, self.size, origin, frame_size)
        if self.augment.enabled and self.flip and self.augment.draw_flip(rng):
            hand = cv2.flip(hand, 1)
        hand = self.augment.photometric_jitter(hand, rng)
        return {"hand": to_tensor(hand), "features": self.features[index], "label": GESTURES.index(record["gesture"]),
                "distance": float(record["distance_m"]), "index": index}


def _shift_into(rect, origin, region_shape, frame_size):
    """Moves the in-frame part of `rect` inside the cached region where it would leave it."""
    x0, y0, w, h = rect
    rx0, ry0 = origin
    rx1, ry1 = rx0 + region_shape[1], ry0 + region_shape[0]
    fx1, fy1 = frame_size
    if x0 < rx0 and rx0 > 0:
        x0 = rx0
    if y0 < ry0 and ry0 > 0:
        y0 = ry0
    if x0 + w > rx1 and rx1 < fx1:
        x0 = rx1 - w
    if y0 + h > ry1 and ry1 < fy1:
        y0 = ry1 - h
    return x0, y0, w, h
