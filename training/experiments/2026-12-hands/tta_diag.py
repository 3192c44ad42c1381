#!/usr/bin/python3
"""Diagnostic (session 13): does reading the locator on a few shifted and scaled person crops (test-
time augmentation, beyond the mirror read the shipped classifier already does) guess the gesture
better? Each view moves the person box before the crop rule (box + diagonal / a on every side):
scale s about the box centre, centre shifted by dx x box width and dy x box height, inside the +-5%
box jitter the locator was trained with (Augmenter.BOX_JITTER). Every view is read with the mirror
read; the views' guess logits are averaged (as the mirror read averages them). Printed: the person-
crop guess of each view alone and of the mean over the views, overall and per distance bin, with the
paired count of samples the mean gets right that the plain view misses and the other way round.
Only the guess: the hand crop is left out. Each view costs one more mirror-read locator run per frame.
Usage: tta_diag.py DATA CACHE LOCATOR [--split val] [--views 1,0,0 0.95,0,0 ...]"""
import argparse
import os
import sys

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from urgr_train import GESTURES  # noqa: E402
from urgr_train.hand_dataset import HandLocatorDataset  # noqa: E402
from urgr_train.hand_stage import load_hand_checkpoint, locate  # noqa: E402
from diag_common import BIN_HEADER, paired, per_bin  # noqa: E402

DEFAULT_VIEWS = ["1,0,0", "0.95,0,0", "1.05,0,0", "1,-0.03,0", "1,0.03,0", "1,0,-0.03", "1,0,0.03"]


def moved_box(box, scale, dx, dy):
    x, y, w, h = (float(v) for v in box)
    cx, cy = x + w / 2 + dx * w, y + h / 2 + dy * h
    nw, nh = w * scale, h * scale
    return [cx - nw / 2, cy - nh / 2, nw, nh]


class ViewDataset(HandLocatorDataset):
    """The unaugmented person crops, of boxes moved by one fixed view. The record's box is moved only
    for the crop, not in `records`: the crop cache is keyed by the records' boxes, so every view
    reads the one cache (its regions cover boxes within the training jitter)."""

    def __init__(self, view, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.view = view

    def __getitem__(self, index):
        record = self.records[index]
        saved = record["person_box"]
        record["person_box"] = moved_box(saved, *self.view)
        try:
            return super().__getitem__(index)
        finally:
            record["person_box"] = saved


def main():
    p = argparse.ArgumentParser()
    p.add_argument("data")
    p.add_argument("cache")
    p.add_argument("locator")
    p.add_argument("--split", default="val")
    p.add_argument("--views", nargs="+", default=DEFAULT_VIEWS, help="scale,dx,dy per view; the first is the base")
    p.add_argument("--threads", type=int, default=2)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    views = [tuple(float(v) for v in text.split(",")) for text in args.views]
    net, _ = load_hand_checkpoint(args.locator, "hand_locator")
    net.eval()
    logits = []
    with torch.no_grad():
        for view in views:
            dataset = ViewDataset(view, args.data, args.split, net.image_size, net.grid, cache_dir=args.cache)
            logits.append(locate(net, dataset, mirror_average=True)[3])
    labels = torch.tensor([GESTURES.index(r["gesture"]) for r in dataset.records])
    distances = [r["distance_m"] for r in dataset.records]
    base = (logits[0].argmax(1) == labels).tolist()
    print(f"{args.split}: {len(labels)} samples, {args.locator}; accuracy overall, then per bin "
          + BIN_HEADER)
    for view, out in zip(views, logits):
        correct = (out.argmax(1) == labels).tolist()
        print(f"  view scale {view[0]:g} dx {view[1]:+g} dy {view[2]:+g}: {100 * sum(correct) / len(correct):.2f}%"
              f"  ({per_bin(correct, distances)})")
    for count in range(2, len(views) + 1):
        mean = (torch.stack(logits[:count]).mean(0).argmax(1) == labels).tolist()
        print(f"  mean of the first {count} views: {100 * sum(mean) / len(mean):.2f}%  ({per_bin(mean, distances)});"
              f" against the first: {paired(mean, base)}")


if __name__ == "__main__":
    main()
