#!/usr/bin/python3
"""Diagnostic (session 5): late fusion of a hand-only net with the locator's person-crop guess, as a
product of experts: logits = person logits + w x hand logits (the sum of the two log-softmaxes up to
a per-sample constant, so the same argmax and softmax). Scored on val at the located centres (window
mean of radius R) per weight w, to choose w on val before any test number is read.
Usage: poe_diag.py LOCATOR.pt HAND_CLASSIFIER.pt DATA CACHE [R] [--split val]"""
import argparse
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from urgr_train.dataset import DISTANCE_BINS, distance_bin  # noqa: E402
from urgr_train.engine import validation_loader  # noqa: E402
from urgr_train.hand_stage import classifier_dataset, load_hand_checkpoint  # noqa: E402

WEIGHTS = (0.0, 0.25, 0.5, 0.75, 1.0, 1.5)


def main():
    p = argparse.ArgumentParser()
    for name in ("locator", "classifier", "data", "cache"):
        p.add_argument(name)
    p.add_argument("radius", type=int, nargs="?", default=2)
    p.add_argument("--split", default="val")
    args = p.parse_args()
    torch.set_num_threads(1)
    locator, _ = load_hand_checkpoint(args.locator, "hand_locator")
    classifier, state = load_hand_checkpoint(args.classifier, "hand_classifier")
    size, side = state["config"]["image_size"], state["hand_crop"]["side_over_box_height"]
    dataset, located = classifier_dataset(args.data, args.split, locator, size, side, a=6.5, cache_dir=args.cache,
                                          window_radius=args.radius)
    person = located[3]
    hand, labels = [], []
    with torch.no_grad():
        for batch in validation_loader(dataset, 64, 0):
            _, h = classifier(batch["hand"], batch["features"], with_aux=True)
            hand.append(h)
            labels.append(batch["label"])
    hand, labels = torch.cat(hand), torch.cat(labels)
    bins = np.array([distance_bin(r["distance_m"]) for r in dataset.records], dtype=object)
    print(f"{args.split}, centre window {args.radius}: person guess {(person.argmax(1) == labels).float().mean():.4f}, "
          f"hand-only {(hand.argmax(1) == labels).float().mean():.4f}")
    for w in WEIGHTS:
        right = ((person + w * hand).argmax(1) == labels).numpy()
        per_bin = " ".join(f"{right[bins == f'{lo}-{hi}'].mean():.3f}" for lo, hi in DISTANCE_BINS)
        print(f"  w={w:<4} all {right.mean():.4f} | per bin {per_bin}")


if __name__ == "__main__":
    main()
