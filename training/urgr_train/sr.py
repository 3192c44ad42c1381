"""Super-resolution in front of the classifier, for training and evaluation, as the runtime does it:
HQ-Net runs only when the person box diagonal is under a threshold (the authors' code: 230 px),
and its output goes through uint8 pixels before the classifier (urgr::SuperResolver returns an
8-bit image). 'bicubic' is applied when the crop is resized (dataset interpolation 'cubic')."""
import hashlib
import os

import torch

from .engine import load_checkpoint
from .models import build_hqnet
from .preprocess import requantise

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


def dataset_description(folder, train_count=None, val_count=None):
    labels = os.path.join(folder, "labels.jsonl")
    digest = hashlib.sha256(open(labels, "rb").read()).hexdigest() if os.path.isfile(labels) else None
    return {"folder": os.path.abspath(folder), "labels_sha256": digest, "train_records": train_count,
            "val_records": val_count}
