"""A crop cache: every pixel the datasets can read from a split's frames, decoded once.

Decoding a 640x480 JPEG costs more than everything else a training sample needs from its frame, so
the cache keeps, per record, the frame region that any crop of the record can touch - the crop
rule's rectangle of the person box grown to cover every box-jitter draw (scale and centre shift up to
`jitter`), clamped to the frame - at the frame's own resolution, plus the HQ-Net target (the
`hr_image` part of the webcam crop, resized to the net input). The datasets crop that region with
the frame's coordinates and size (crop.crop_person's origin / frame_size), so a cached crop is byte
for byte the runtime crop of the frame, augmentation included (tests/test_crop_cache.py).

Layout of one cache (a folder DIR/<split>-<key16>/, written under a temporary name and renamed):
  meta.json   key, parameters, record count, bytes
  index.npz   per record: line (labels.jsonl line), offset/height/width of its region in regions.u8,
              origin x/y and frame width/height, hr index (-1: none), label, distance, diag, arm
  regions.u8  the regions, uint8 BGR, row-major, one after the other
  hr.u8       [n_hr, size, size, 3] uint8 HQ-Net targets
The key hashes the split's records (their JSON and line numbers), the size and mtime of every image
they name, the crop rule's a, the jitter bound, the target size and the format version, so any change
of labels, images or parameters selects a fresh cache; an older cache of the same split and folder is
removed when the new one covers its records (not when a subset of the split is opened)."""
import hashlib
import json
import math
import multiprocessing
import os
import shutil
import time

import numpy as np

from . import GESTURES
from .crop import crop_rect, resize

CACHE_VERSION = 1
ARMS = {None: 0, "left": 1, "right": 2}


def envelope(person_box, frame_width, frame_height, a, jitter):
    """(x0, y0, x1, y1): the frame region that holds the crop rectangle of every box within `jitter`
    of person_box (Augmenter.jitter_box: scale 1 +- jitter, centre +- jitter * w/h), with one pixel of
    slack for float rounding, clamped to the frame."""
    x, y, w, h = (float(v) for v in person_box)
    grow = 1.0 + jitter
    margin = math.hypot(w, h) / a
    half_w = jitter * w + grow * (w / 2 + margin)
    half_h = jitter * h + grow * (h / 2 + margin)
    cx, cy = x + w / 2, y + h / 2
    x0 = max(0, math.floor(cx - half_w) - 1)
    y0 = max(0, math.floor(cy - half_h) - 1)
    x1 = min(frame_width, math.ceil(cx + half_w) + 1)
    y1 = min(frame_height, math.ceil(cy + half_h) + 1)
    if x1 <= x0 or y1 <= y0:
        crop_rect(person_box, frame_width, frame_height, a)  # raises the crop rule's own error
    return x0, y0, x1, y1


def _file_stamp(path):
    try:
        st = os.stat(path)
        return [st.st_size, st.st_mtime_ns]
    except OSError:
        return None


def cache_key(folder, records, a, jitter, size):
    digest = hashlib.sha256()
    digest.update(json.dumps({"version": CACHE_VERSION, "a": a, "jitter": jitter, "size": size}).encode())
    for record in records:
        clean = {k: v for k, v in record.items() if k != "_line"}
        stamps = [_file_stamp(os.path.join(folder, record[k])) for k in ("image", "hr_image") if record.get(k)]
        digest.update(json.dumps([record.get("_line"), clean, stamps], sort_keys=True).encode())
    return digest.hexdigest()


def _cache_entry(job):
    """One record's region and HQ-Net target (runs in a worker process)."""
    # Imported here: dataset imports this module.
    from .dataset import hr_region, load_image
    folder, record, a, jitter, size = job
    image = load_image(folder, record["image"], record)
    height, width = image.shape[:2]
    x0, y0, x1, y1 = envelope(record["person_box"], width, height, a, jitter)
    region = np.ascontiguousarray(image[y0:y1, x0:x1])
    target = None
    if record.get("hr_image"):
        hr = load_image(folder, record["hr_image"], record)
        target = np.ascontiguousarray(resize(hr_region(hr, record, image.shape, a), size, size))
    return region, (x0, y0, width, height), target


def build(folder, records, path, a, jitter, size, workers=2, log=print):
    """Writes the cache of `records` to `path` (a temporary folder beside it, then renamed)."""
    tmp = f"{path}.tmp{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    os.makedirs(tmp)
    n = len(records)
    index = {k: np.zeros(n, dtype=t) for k, t in (
        ("line", np.int64), ("offset", np.int64), ("height", np.int32), ("width", np.int32),
        ("origin_x", np.int32), ("origin_y", np.int32), ("frame_width", np.int32), ("frame_height", np.int32),
        ("hr", np.int64), ("label", np.int64), ("distance", np.float64), ("diag", np.float64), ("arm", np.int8))}
    jobs = ((folder, r, a, jitter, size) for r in records)
    started, offset, n_hr = time.time(), 0, 0
    pool = multiprocessing.Pool(workers) if workers > 1 else None
    try:
        results = pool.imap(_cache_entry, jobs, chunksize=16) if pool else map(_cache_entry, jobs)
        with open(os.path.join(tmp, "regions.u8"), "wb") as regions, open(os.path.join(tmp, "hr.u8"), "wb") as hrs:
            for i, (record, (region, (x0, y0, width, height), target)) in enumerate(zip(records, results)):
                regions.write(region.tobytes())
                box = record["person_box"]
                values = {"line": record["_line"], "offset": offset, "height": region.shape[0],
                          "width": region.shape[1], "origin_x": x0, "origin_y": y0, "frame_width": width,
                          "frame_height": height, "hr": -1, "label": GESTURES.index(record["gesture"]),
                          "distance": float(record["distance_m"]), "diag": math.hypot(box[2], box[3]),
                          "arm": ARMS.get(record.get("arm"), 0)}
                offset += region.size
                if target is not None:
                    hrs.write(target.tobytes())
                    values["hr"], n_hr = n_hr, n_hr + 1
                for k, v in values.items():
                    index[k][i] = v
                if log and (i + 1) % 2000 == 0:
                    log(f"crop cache: {i + 1}/{n} records ({(i + 1) / (time.time() - started):.0f}/s)")
    finally:
        if pool:
            pool.close()
            pool.join()
    np.savez(os.path.join(tmp, "index.npz"), **index)
    return tmp, offset, n_hr, time.time() - started


def _remove_superseded(cache_dir, path, folder, split, records):
    """Removes the older caches of the same split of the same dataset folder whose records this new
    cache covers (labels or images changed, or the labels file grew), so disk use does not pile up.
    A cache of records this one lacks (a run on the full split while a diagnostic opens a subset) is
    kept: deleting it would pull the files from under the run that has it open."""
    lines = {r.get("_line") for r in records}
    for name in os.listdir(cache_dir):
        other = os.path.join(cache_dir, name)
        if not name.startswith(f"{split}-") or other == path or ".tmp" in name:
            continue
        try:
            with open(os.path.join(other, "meta.json"), encoding="utf-8") as f:
                meta = json.load(f)
            with np.load(os.path.join(other, "index.npz")) as index:
                covered = set(int(v) for v in index["line"]) <= lines
        except (OSError, ValueError, KeyError):
            continue  # unreadable (e.g. half-written by another process): not ours to judge
        if meta.get("data") == os.path.abspath(folder) and covered:
            shutil.rmtree(other, ignore_errors=True)


class CropCache:
    """The cache of one split; open() builds it when missing or stale (see the module doc)."""

    def __init__(self, path):
        self.path = path
        with open(os.path.join(path, "meta.json"), encoding="utf-8") as f:
            self.meta = json.load(f)
        with np.load(os.path.join(path, "index.npz")) as index:
            self.index = {k: index[k] for k in index.files}
        self.a, self.jitter, self.size = self.meta["a"], self.meta["jitter"], self.meta["size"]
        # Memory maps opened here are shared with forked DataLoader workers.
        self.regions = np.memmap(os.path.join(path, "regions.u8"), dtype=np.uint8, mode="r") \
            if self.meta["region_bytes"] else np.zeros(0, np.uint8)
        self.hr = np.memmap(os.path.join(path, "hr.u8"), dtype=np.uint8, mode="r",
                            shape=(self.meta["hr_count"], self.size, self.size, 3)) \
            if self.meta["hr_count"] else None
        self.position = {int(line): i for i, line in enumerate(self.index["line"])}

    @staticmethod
    def open(cache_dir, folder, records, split, a, jitter, size, workers=2, log=print):
        """The cache of `records` (one split of `folder`) under cache_dir, built when missing."""
        key = cache_key(folder, records, a, jitter, size)
        path = os.path.join(cache_dir, f"{split}-{key[:16]}")
        meta_path = os.path.join(path, "meta.json")
        if os.path.isfile(meta_path):
            with open(meta_path, encoding="utf-8") as f:
                if json.load(f).get("key") == key:
                    return CropCache(path)
        os.makedirs(cache_dir, exist_ok=True)
        if log:
            log(f"crop cache: building {path} ({len(records)} records of {folder} split {split!r})")
        tmp, region_bytes, n_hr, seconds = build(folder, records, path, a, jitter, size, workers, log)
        meta = {"format": "urgr-crop-cache", "version": CACHE_VERSION, "key": key,
                "data": os.path.abspath(folder), "split": split, "records": len(records), "a": a,
                "jitter": jitter, "size": size, "region_bytes": region_bytes, "hr_count": n_hr,
                "build_seconds": round(seconds, 1)}
        with open(os.path.join(tmp, "meta.json"), "w", encoding="utf-8") as f:
            json.dump(meta, f, indent=1)
        shutil.rmtree(path, ignore_errors=True)
        try:
            os.replace(tmp, path)
        except OSError:  # another process (a DDP rank) renamed its identical build first
            shutil.rmtree(tmp, ignore_errors=True)
        _remove_superseded(cache_dir, path, folder, split, records)
        if log:
            log(f"crop cache: {len(records)} records, {region_bytes / 2 ** 20:.0f} MiB regions, "
                f"{n_hr} hr targets in {seconds:.0f} s")
        return CropCache(path)

    def check(self, a, jitter, size=None):
        """Refuses a cache made for another crop rule, a smaller jitter bound or another target size."""
        if abs(self.a - a) > 1e-12:
            raise ValueError(f"crop cache {self.path}: made for crop a={self.a}, dataset uses a={a}")
        if jitter > self.jitter + 1e-12:
            raise ValueError(f"crop cache {self.path}: covers box jitter {self.jitter}, dataset draws {jitter}")
        if size is not None and self.hr is not None and size != self.size:
            raise ValueError(f"crop cache {self.path}: HQ-Net targets are {self.size} px, dataset uses {size}")

    def _row(self, record):
        row = self.position.get(record["_line"])
        if row is None:
            raise KeyError(f"crop cache {self.path} has no record for labels.jsonl line {record['_line']}")
        return row

    def frame(self, record):
        """(region HxWx3 uint8, (origin_x, origin_y), (frame_width, frame_height)) of a record."""
        i = self._row(record)
        h, w, offset = int(self.index["height"][i]), int(self.index["width"][i]), int(self.index["offset"][i])
        region = self.regions[offset:offset + h * w * 3].reshape(h, w, 3)
        origin = (int(self.index["origin_x"][i]), int(self.index["origin_y"][i]))
        return region, origin, (int(self.index["frame_width"][i]), int(self.index["frame_height"][i]))

    def hr_target(self, record):
        """The HQ-Net target (size x size x 3 uint8) of a record with hr_image."""
        j = int(self.index["hr"][self._row(record)])
        if j < 0 or self.hr is None:
            raise KeyError(f"crop cache {self.path}: labels.jsonl line {record['_line']} has no hr target")
        return np.asarray(self.hr[j])
