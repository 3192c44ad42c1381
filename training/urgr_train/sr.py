"""Super-resolution in front of the classifier, for training and evaluation, as the runtime does it:
HQ-Net runs only when the person box diagonal is under a threshold (the authors' code: 230 px),
and its output goes through uint8 pixels before the classifier (urgr::SuperResolver returns an
8-bit image). 'bicubic' is applied when the crop is resized (dataset interpolation 'cubic')."""
import hashlib
import json
import os
import time

import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset

from . import GESTURES
from .crop import box_diagonal
from .engine import load_checkpoint
from .models import build_hqnet
from .onnx_tools import sha256_of
from .preprocess import requantise, to_pixels, to_tensor
from .paths import portable_path

SR_MODES = ("none", "bicubic", "hqnet")
DEFAULT_SR_MAX_DIAG = 230.0


def load_hqnet(path, device):
    state = load_checkpoint(path)
    if state.get("task") != "hqnet":
        raise SystemExit(f"{path} is not an HQ-Net checkpoint (task {state.get('task')!r})")
    model = build_hqnet(**state["config"])
    model.load_state_dict(state["model"])
    return model.to(device).eval(), state


def enhance_batch(images, edges, diags, hqnet, max_diag):
    """images [B,3,S,S] normalised; rows whose box diagonal < max_diag are replaced by the
    requantised HQ-Net output. Returns (images, mask of enhanced rows)."""
    mask = diags < max_diag
    if hqnet is None or not bool(mask.any()):
        return images, mask
    images = images.clone()
    with torch.no_grad():
        images[mask] = requantise(hqnet(images[mask], edges[mask]))
    return images, mask


def hqnet_front(hqnet, records, max_diag):
    """The runtime's SR front for the hand locator, as a function (images [B,3,S,S], record indices
    [B]) -> images: HQ-Net on the person crop when the record's box diagonal is under max_diag
    (urgr::Recognizer), its Canny input computed from the uint8 crop as urgr::SuperResolver does, the
    output requantised to uint8. `records` are the dataset's, in its order. Used by evaluate.py (the
    SR rows) and by train_hand.py --sr-model hqnet (a locator trained behind HQ-Net)."""
    from .preprocess import canny_edges, to_image
    diagonals = torch.tensor([box_diagonal(r["person_box"]) for r in records])

    def enhance(images, indices):
        edges = torch.stack([torch.from_numpy(canny_edges(to_image(image)))[None] for image in images])
        return enhance_batch(images, edges.to(images.device), diagonals[indices.cpu()].to(images.device),
                             hqnet, max_diag)[0]
    return enhance


def trained_front(locator_state):
    """The SR front a hand locator checkpoint was trained behind (train_hand.py --sr-model), as a dict
    {'model': none|bicubic|hqnet[, 'hqnet_checkpoint', 'max_diag']}; checkpoints from before the
    option: none. Whoever runs the locator (fuse_hand.py, the classifier stage, evaluate.py) puts
    the same front in front of it unless told otherwise."""
    return dict(locator_state.get("sr_front") or {"model": "none"})


def build_front(front, image_size, device="cpu"):
    """(for_records, person-crop interpolation) of a front dict (trained_front's form): for_records(records)
    gives the enhance function over a dataset's records for hand_stage.classifier_dataset / locate
    (None without HQ-Net). HQ-Net is loaded once here, however many splits use it; `image_size` is
    the locator's input, which an HQ-Net front must restore to."""
    if front["model"] not in SR_MODES:
        raise SystemExit(f"unknown SR front {front['model']!r} (one of {', '.join(SR_MODES)})")
    if front["model"] != "hqnet":
        return (lambda records: None), "cubic" if front["model"] == "bicubic" else "runtime"
    path = front["hqnet_checkpoint"]
    if not os.path.isfile(path):
        raise SystemExit(f"the HQ-Net front's checkpoint {path} is missing (the locator was trained behind it; "
                         "evaluate.py can name another with --sr-model hqnet --hqnet-checkpoint)")
    hqnet, state = load_hqnet(path, device)
    if state["config"]["image_size"] != image_size:
        raise SystemExit(f"HQ-Net {path} restores {state['config']['image_size']}-px crops, the hand locator takes "
                         f"{image_size} px: the runtime would crop for one and feed the other")
    max_diag = front.get("max_diag", DEFAULT_SR_MAX_DIAG)
    return (lambda records: hqnet_front(hqnet, records, max_diag)), "runtime"


def dataset_description(folder, train_count=None, val_count=None):
    labels = os.path.join(folder, "labels.jsonl")
    digest = None
    if os.path.isfile(labels):
        with open(labels, "rb") as f:
            digest = hashlib.sha256(f.read()).hexdigest()
    return {"folder": portable_path(folder), "labels_sha256": digest, "train_records": train_count,
            "val_records": val_count}


class SrMemo(Dataset):
    """The classifier inputs after the SR front (HQ-Net on far users, requantised to uint8 as at run
    time), computed once per HQ-Net checkpoint instead of at every step: `variants` epochs of the
    dataset's own augmentation draws (epoch v of `dataset`, v < variants) are run through `front`
    and stored; training epoch e reads variant e % variants. For e < variants the inputs are those of
    HQ-Net run online (up to float rounding of a different batch: +-1 pixel level, rarely); later
    epochs reuse those draws. Stored beside the dataset's crop cache as sr-<key16>.u8 + .json, keyed
    by the checkpoint's sha256, the crop cache, seed, augmentation, interpolation, size and max_diag.
    Items: {'image', 'label', 'distance', 'diag', 'index'} as GestureDataset gives them."""

    def __init__(self, dataset, front, checkpoint, variants, batch_size=64, workers=0, device="cpu", log=print):
        if dataset.cache is None:
            raise ValueError("SR memo: the dataset needs a crop cache (--cache)")
        if variants < 1:
            raise ValueError(f"SR memo: variants must be >= 1, got {variants}")
        self.dataset, self.variants, self.epoch = dataset, variants, 0
        size = dataset.size
        spec = {"format": "urgr-sr-memo", "version": 1, "hqnet_sha256": sha256_of(checkpoint),
                "crop_cache": dataset.cache.meta["key"], "seed": dataset.seed, "augment": dataset.augment.enabled,
                "interpolation": dataset.interpolation, "size": size, "max_diag": front.max_diag,
                "variants": variants, "records": len(dataset)}
        key = hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()
        self.path = os.path.join(dataset.cache.path, f"sr-{key[:16]}.u8")
        shape = (variants, len(dataset), size, size, 3)
        if not os.path.isfile(self.path + ".json"):
            self._build(front, shape, spec, batch_size, workers, device, log)
        self.images = np.memmap(self.path, dtype=np.uint8, mode="r", shape=shape)

    def _build(self, front, shape, spec, batch_size, workers, device, log):
        tmp = f"{self.path}.tmp{os.getpid()}"
        images = np.memmap(tmp, dtype=np.uint8, mode="w+", shape=shape)
        started = time.time()
        if log:
            log(f"SR memo: running the SR front on {shape[1]} crops x {shape[0]} augmentation draws -> {self.path}")
        saved_epoch = self.dataset.epoch
        with torch.no_grad():
            for variant in range(shape[0]):
                self.dataset.set_epoch(variant)
                row = 0
                for batch in DataLoader(self.dataset, batch_size=batch_size, shuffle=False, num_workers=workers):
                    pixels = to_pixels(front(batch, device)).to(torch.uint8).permute(0, 2, 3, 1).cpu().numpy()
                    images[variant, row:row + len(pixels)] = pixels
                    row += len(pixels)
                if log:
                    log(f"SR memo: draw {variant + 1}/{shape[0]} done ({time.time() - started:.0f} s)")
        self.dataset.set_epoch(saved_epoch)
        images.flush()
        del images
        os.replace(tmp, self.path)
        with open(self.path + ".json.tmp", "w", encoding="utf-8") as f:
            json.dump({**spec, "build_seconds": round(time.time() - started, 1)}, f, indent=1)
        os.replace(self.path + ".json.tmp", self.path + ".json")

    def set_epoch(self, epoch):
        self.epoch = epoch

    def __len__(self):
        return len(self.dataset)

    def __getitem__(self, index):
        record = self.dataset.records[index]
        return {"image": to_tensor(np.asarray(self.images[self.epoch % self.variants, index])),
                "label": GESTURES.index(record["gesture"]), "distance": float(record["distance_m"]),
                "diag": box_diagonal(record["person_box"]), "index": index}


def hqnet_view(hqnet, image, box):
    """(image, box, factor): `image` upscaled by `factor` with HQ-Net's restoration of the person's
    crop pasted over the crop region, and the box in its pixels."""
    import cv2
    from .crop import crop_rect, resize
    from .preprocess import canny_edges, to_image
    size = hqnet.image_size
    x0, y0, w, h = crop_rect(box, image.shape[1], image.shape[0], hqnet.crop_a)
    crop = resize(image[y0:y0 + h, x0:x0 + w], size, size)
    with torch.no_grad():
        restored = requantise(hqnet(to_tensor(crop)[None], torch.from_numpy(canny_edges(crop))[None, None]))[0]
    factor = max(1.0, size / max(w, h))
    big = cv2.resize(image, (round(image.shape[1] * factor), round(image.shape[0] * factor)),
                     interpolation=cv2.INTER_CUBIC)
    bx0, by0 = round(x0 * factor), round(y0 * factor)
    bw = min(round(w * factor), big.shape[1] - bx0)
    bh = min(round(h * factor), big.shape[0] - by0)
    big[by0:by0 + bh, bx0:bx0 + bw] = cv2.resize(to_image(restored), (bw, bh), interpolation=cv2.INTER_CUBIC)
    return big, [v * factor for v in box], factor


def load_hqnet_view(path):
    """An HQ-Net checkpoint for hqnet_view(): the net, its input size and the crop rule's a."""
    model, state = load_hqnet(path, "cpu")
    model.image_size = state["config"].get("image_size", 96)
    model.crop_a = (state.get("args") or {}).get("crop_a", 6.5)  # the crop rule it was trained on
    return model
