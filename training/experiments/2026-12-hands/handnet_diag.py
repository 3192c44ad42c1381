#!/usr/bin/python3
"""Diagnostic (session 11, committed in session 12): the hand-only (aux) head of a hand classifier
checkpoint on val, six-way and 4-way over the hand-shape classes (thumbs down / up, stop, beckoning)
per distance bin, at the locator's centres (window mean r=2, mirror read: as the shipped pair reads
it) and at the labelled hand centres. The hand crop side is the checkpoint's own. Saves the hand
logits beside the checkpoint (CLASSIFIER.handlogits) for later pairing.
Usage: handnet_diag.py CLASSIFIER.pt [--locator models/hand_locator.onnx] [--data /work/data/synth]
       [--cache /work/data/cache]"""
import argparse
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
import fuse_hand  # noqa: E402
from urgr_train import GESTURES  # noqa: E402
from urgr_train.dataset import DISTANCE_BINS, distance_bin  # noqa: E402
from urgr_train.hand_dataset import HandClassifierDataset, hand_centre  # noqa: E402
from urgr_train.hand_stage import classifier_dataset, load_hand_checkpoint  # noqa: E402

HAND_SHAPES = [GESTURES.index(g) for g in ("thumbs_down", "thumbs_up", "stop", "beckoning")]


def main():
    p = argparse.ArgumentParser()
    p.add_argument("classifier")
    p.add_argument("--locator", default="models/hand_locator.onnx")
    p.add_argument("--data", default="/work/data/synth")
    p.add_argument("--cache", default="/work/data/cache")
    args = p.parse_args()
    torch.set_num_threads(1)
    locator, _ = load_hand_checkpoint(args.locator, "hand_locator")
    net, state = load_hand_checkpoint(args.classifier, "hand_classifier")
    side = state["hand_crop"]["side_over_box_height"]
    located_set, located = classifier_dataset(args.data, "val", locator, net.image_size, side, 6.5, args.cache,
                                              window_radius=2, mirror_average=True)
    centres = located[0].numpy().copy()
    for i, record in enumerate(located_set.records):
        true = hand_centre(record)
        # A labelled hand past the frame's edge (an arm the frame cuts) keeps the located centre, as
        # training does: a tight crop around it would lie wholly outside the frame.
        if true is not None and 0 <= true[0] < record["camera"]["width"] and 0 <= true[1] < record["camera"]["height"]:
            centres[i] = true
    labelled_set = HandClassifierDataset(args.data, "val", net.image_size, side, (centres, located[1]), a=6.5,
                                         records=located_set.records, cache_dir=args.cache)
    bins = np.array([distance_bin(r["distance_m"]) for r in located_set.records])
    saved = {}
    for name, dataset in (("located", located_set), ("labelled", labelled_set)):
        _, hand, labels = fuse_hand.val_logits(net, dataset)
        saved[name] = hand
        cells = []
        for low, high in DISTANCE_BINS:
            inside = torch.tensor(bins == f"{low}-{high}") & torch.isin(labels, torch.tensor(HAND_SHAPES))
            truth = torch.tensor([HAND_SHAPES.index(x) for x in labels[inside].tolist()])
            cells.append(f"{low}-{high}:{(hand[inside][:, HAND_SHAPES].argmax(1) == truth).float().mean().item():.3f}")
        print(name, "six-way", round((hand.argmax(1) == labels).float().mean().item(), 3), "4-way", " ".join(cells))
    torch.save(saved, args.classifier + ".handlogits")


if __name__ == "__main__":
    main()
