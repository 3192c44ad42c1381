"""The urgr dataset format (shared with the C++ side; training/README.md documents it): a folder with
images and labels.jsonl, one JSON object per line. Two views of it:
- GestureDataset: the person crop (crop rule) -> classifier input, with the gesture label;
- HQPairDataset: HQ-Net (input, target) pairs: the webcam crop and the crop of `hr_image` (the same
  scene through a zoomed lens) where a record has one, else the paper's degradation of a near crop.
Augmentation is deterministic: every sample draws from a generator seeded by (seed, epoch, index).
With a crop cache (cache_dir, crop_cache.py) both read the frame regions decoded once instead of the
image files; the crops are the same bytes."""
import json
import math
import os

import cv2
import numpy as np
import torch
from torch.utils.data import Dataset

from . import GESTURES
from .crop import DEFAULT_A, RUNTIME_INTERPOLATION, box_diagonal, crop_person, crop_rect, resize
from .crop_cache import CropCache
from .degradation import degrade
from .pose_maps import keypoint_maps
from .preprocess import canny_edges, to_tensor

REQUIRED_KEYS = ("image", "gesture", "distance_m", "person_box")
DISTANCE_BINS = ((2, 5), (5, 10), (10, 15), (15, 20), (20, 25), (25, 28))


def distance_bin(distance_m):
    """Label of the evaluation bin of a distance ('2-5' ... '25-28'; the last bin includes 28),
    'unknown' for NaN (distance_m null), 'other' outside 2-28 m."""
    if math.isnan(distance_m):
        return "unknown"
    for low, high in DISTANCE_BINS:
        if low <= distance_m < high or (high == DISTANCE_BINS[-1][1] and distance_m == high):
            return f"{low}-{high}"
    return "other"


def read_labels(folder):
    """Parses folder/labels.jsonl; raises ValueError naming the file and line of a bad record."""
    path = os.path.join(folder, "labels.jsonl")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"dataset: no labels file {path}")
    records = []
    with open(path, encoding="utf-8") as f:
        for line_no, line in enumerate(f, 1):
            if not line.strip():
                continue
            where = f"{path}:{line_no}"
            try:
                record = json.loads(line)
            except json.JSONDecodeError as err:
                raise ValueError(f"dataset: {where}: not JSON ({err})") from None
            missing = [k for k in REQUIRED_KEYS if k not in record]
            if missing:
                raise ValueError(f"dataset: {where}: missing keys {missing}")
            if record["gesture"] not in GESTURES:
                raise ValueError(f"dataset: {where}: unknown gesture {record['gesture']!r}; expected one of {GESTURES}")
            box = record["person_box"]
            if box is None:
                raise ValueError(f"dataset: {where}: person_box is null; training crops by the box, so label "
                                 f"the boxes first (e.g. with the person detector)")
            if not (isinstance(box, list) and len(box) == 4 and all(isinstance(v, (int, float)) for v in box)
                    and box[2] > 0 and box[3] > 0):
                raise ValueError(f"dataset: {where}: person_box must be [x, y, w, h] with w, h > 0, got {box}")
            distance = record["distance_m"]
            if distance is None:
                record["distance_m"] = float("nan")  # unknown: no distance bin, never a degradation pair
            elif not isinstance(distance, (int, float)):
                raise ValueError(f"dataset: {where}: distance_m must be a number or null, got {distance!r}")
            record["_line"] = line_no
            records.append(record)
    if not records:
        raise ValueError(f"dataset: {path} has no records")
    return records


def select_split(records, split):
    """Records of one split ('train', 'val', 'test'); 'all' keeps every record."""
    if split == "all":
        return list(records)
    return [r for r in records if r.get("split") == split]


def load_image(folder, relative, record):
    path = os.path.join(folder, relative)
    image = cv2.imread(path, cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError(f"dataset: cannot read image {path} (labels.jsonl line {record.get('_line')})")
    return image


class Augmenter:
    """Box jitter (a detector's noise), horizontal flip (a mirrored arm is the same gesture),
    brightness/contrast jitter. Disabled -> identity."""
    BOX_JITTER = 0.05  # also the bound that crop caches cover

    def __init__(self, enabled, box_jitter=BOX_JITTER, flip=0.5, photometric=0.15):
        self.enabled, self.box_jitter, self.flip, self.photometric = enabled, box_jitter, flip, photometric

    def jitter_box(self, box, rng):
        if not self.enabled or self.box_jitter <= 0:
            return list(box)
        x, y, w, h = box
        j = self.box_jitter
        scale = 1.0 + rng.uniform(-j, j)
        nw, nh = w * scale, h * scale
        cx = x + w / 2 + rng.uniform(-j, j) * w
        cy = y + h / 2 + rng.uniform(-j, j) * h
        return [cx - nw / 2, cy - nh / 2, nw, nh]

    def draw_flip(self, rng):
        return self.enabled and rng.random() < self.flip

    def photometric_jitter(self, image, rng):
        if not self.enabled or self.photometric <= 0:
            return image
        p = self.photometric
        gain = 1.0 + rng.uniform(-p, p)
        offset = rng.uniform(-p, p) * 64.0
        return np.clip(image.astype(np.float32) * gain + offset, 0, 255).astype(np.uint8)


class _SeededDataset(Dataset):
    def __init__(self, seed):
        self.seed, self.epoch = seed, 0
        self.cache = None

    @staticmethod
    def select_records(folder, split, records):
        """The records of `split` (from `records`, else folder/labels.jsonl); ValueError when none."""
        selected = select_split(records if records is not None else read_labels(folder), split)
        if not selected:
            raise ValueError(f"dataset: {folder} has no records with split {split!r}")
        return selected

    def set_epoch(self, epoch):
        self.epoch = epoch

    def rng(self, index):
        return np.random.default_rng([self.seed, self.epoch, index])

    def use_cache(self, cache_dir, records, split, cache_workers):
        """Reads frames from the crop cache of `records` (the whole split) under cache_dir, built
        when missing or stale."""
        self.cache = CropCache.open(cache_dir, self.folder, records, split, self.a, Augmenter.BOX_JITTER,
                                    self.size, workers=cache_workers)
        self.cache.check(self.a, self.augment.box_jitter if self.augment.enabled else 0.0, self.size)

    def frame(self, record):
        """(pixels, origin of the pixels in the frame, frame (width, height)): the whole image, or
        its cached region."""
        if self.cache is not None:
            return self.cache.frame(record)
        image = load_image(self.folder, record["image"], record)
        return image, (0, 0), (image.shape[1], image.shape[0])


class GestureDataset(_SeededDataset):
    """Items: {'image': 3xSxS normalised, 'label', 'distance', 'diag' (person box diagonal in frame
    pixels), 'index'} (+ 'edges' 1xSxS when with_edges, for HQ-Net applied by the trainer).
    interpolation: how the crop is resized ('runtime' = as the C++ core, 'cubic' = the paper's
    bicubic SR baseline). pose: (image path -> keypoints [K, 3], keypoint names) from pose_cache.load:
    'image' then carries K more channels, the keypoints' maps in the crop (pose_maps.py)."""

    def __init__(self, folder, split, size, a=DEFAULT_A, augment=False, seed=0, interpolation=RUNTIME_INTERPOLATION,
                 with_edges=False, records=None, cache_dir=None, cache_workers=2, pose=None):
        super().__init__(seed)
        self.folder, self.size, self.a = folder, size, a
        self.records = self.select_records(folder, split, records)
        self.pose = pose
        if pose is not None:
            missing = [r["image"] for r in self.records if r["image"] not in pose[0]]
            if missing:
                raise ValueError(f"{len(missing)} records of {folder} ({split}) have no cached pose, e.g. "
                                 f"{missing[0]}: run python3 -m training.cache_pose --data {folder}")
        self.augment = Augmenter(augment)
        self.interpolation, self.with_edges = interpolation, with_edges
        if cache_dir:
            self.use_cache(cache_dir, self.records, split, cache_workers)

    def __len__(self):
        return len(self.records)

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
        pixels = to_tensor(crop)
        if self.pose is not None:
            keypoints, names = self.pose[0][record["image"]], self.pose[1]
            maps = keypoint_maps(keypoints, box, frame_size, self.size, self.a, names, flip)
            pixels = torch.cat([pixels, torch.from_numpy(maps)], 0)
        item = {"image": pixels, "label": GESTURES.index(record["gesture"]),
                "distance": float(record["distance_m"]), "diag": box_diagonal(record["person_box"]),
                "index": index}
        if self.with_edges:
            item["edges"] = torch.from_numpy(canny_edges(crop))[None]
        return item


def hr_region(hr, record, frame_shape, a):
    """The part of `hr_image` that shows the webcam crop of `record`:
    - with `hr_crop` [x, y, w, h] (the frame region that hr_image renders, stretched to its size),
      the crop rectangle mapped into hr pixels (the whole image when the two agree);
    - with `hr_person_box` (a box in hr_image pixels), the crop rule applied to it;
    - else the whole hr_image (taken as already cropped to the webcam crop's region)."""
    if record.get("hr_crop"):
        cx, cy, cw, ch = crop_rect(record["person_box"], frame_shape[1], frame_shape[0], a)
        hx, hy, hw, hh = record["hr_crop"]
        sx, sy = hr.shape[1] / hw, hr.shape[0] / hh
        x0 = max(0, int(round((cx - hx) * sx)))
        y0 = max(0, int(round((cy - hy) * sy)))
        x1 = min(hr.shape[1], int(round((cx + cw - hx) * sx)))
        y1 = min(hr.shape[0], int(round((cy + ch - hy) * sy)))
        if x1 <= x0 or y1 <= y0:
            raise ValueError(f"dataset: hr_crop {record['hr_crop']} does not overlap the crop of person_box "
                             f"{record['person_box']} (labels.jsonl line {record.get('_line')})")
        return hr[y0:y1, x0:x1]
    if record.get("hr_person_box"):
        x0, y0, w, h = crop_rect(record["hr_person_box"], hr.shape[1], hr.shape[0], a)
        return hr[y0:y0 + h, x0:x0 + w]
    return hr


class HQPairDataset(_SeededDataset):
    """Items: {'input': 3xSxS, 'edges': 1xSxS, 'target': 3xSxS, 'distance', 'kind' ('hr' or
    'degraded')}. A record with `hr_image` pairs its webcam crop with the matching part of the hr
    image (hr_region: via `hr_crop` or `hr_person_box`, else the whole image). A record without one gives a degradation pair (input =
    degrade(crop), target = crop) when degrade_distance[0] <= distance_m <= degrade_distance[1]
    (the paper trains on 2-8 m, where the crop is sharp enough to be a target); others are skipped."""

    def __init__(self, folder, split, size, a=DEFAULT_A, augment=False, seed=0, jpeg_quality=(10, 40),
                 degrade_distance=(2.0, 8.0), records=None, input_interpolation=RUNTIME_INTERPOLATION,
                 cache_dir=None, cache_workers=2):
        super().__init__(seed)
        self.folder, self.size, self.a = folder, size, a
        self.input_interpolation = input_interpolation
        self.jpeg_quality, self.degrade_distance = jpeg_quality, degrade_distance
        candidates = select_split(records if records is not None else read_labels(folder), split)
        self.records = [r for r in candidates if r.get("hr_image") or
                        degrade_distance[0] <= r["distance_m"] <= degrade_distance[1]]
        if not self.records:
            raise ValueError(f"dataset: {folder} split {split!r} has no HQ-Net pairs (no hr_image and no "
                             f"record at {degrade_distance[0]}-{degrade_distance[1]} m)")
        self.augment = Augmenter(augment, photometric=0.0)
        if cache_dir:
            self.use_cache(cache_dir, candidates, split, cache_workers)

    def __len__(self):
        return len(self.records)

    def __getitem__(self, index):
        record = self.records[index]
        rng = self.rng(index)
        image, origin, frame_size = self.frame(record)
        if record.get("hr_image"):
            crop = crop_person(image, record["person_box"], self.size, self.size, self.a, self.input_interpolation,
                               origin, frame_size)
            if self.cache is not None:
                target = self.cache.hr_target(record)
            else:
                hr = load_image(self.folder, record["hr_image"], record)
                target = resize(hr_region(hr, record, (frame_size[1], frame_size[0]), self.a), self.size, self.size)
            degraded, kind = crop, "hr"
        else:
            crop = crop_person(image, record["person_box"], self.size, self.size, self.a, origin=origin,
                               frame_size=frame_size)
            quality = int(rng.integers(self.jpeg_quality[0], self.jpeg_quality[1] + 1))
            target, degraded, kind = crop, degrade(crop, quality), "degraded"
        if self.augment.draw_flip(rng):
            target, degraded = cv2.flip(target, 1), cv2.flip(degraded, 1)
        return {"input": to_tensor(degraded), "edges": torch.from_numpy(canny_edges(degraded))[None],
                "target": to_tensor(target), "distance": float(record["distance_m"]), "kind": kind}


def psnr_from_mse(mse_pixels):
    """PSNR in dB for an MSE in 0..255 pixel units (L = 255)."""
    return float("inf") if mse_pixels <= 0 else 10.0 * math.log10(255.0 ** 2 / mse_pixels)
