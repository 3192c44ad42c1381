#!/usr/bin/python3
"""Diagnostic (session 13): does the locator fit its own training records? Its person-crop guess
(unaugmented crops, mirror read, as the shipped classifier reads it) on the first N records of the
train split it was trained on and on val, overall and per distance bin, with the cross-entropy. A
train score far above val says it overfits (more data, regularisation); close to it, that it cannot
fit them (more capacity, or records that cannot be read).
Usage: fit_diag.py DATA LOCATOR [--count 2000] [--val-data DIR] [--cache /tmp/urgr-fit-cache]"""
import argparse
import os
import sys

import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from urgr_train import GESTURES  # noqa: E402
from urgr_train.dataset import read_labels, select_split  # noqa: E402
from urgr_train.hand_dataset import HandLocatorDataset  # noqa: E402
from urgr_train.hand_stage import load_hand_checkpoint, locate  # noqa: E402
from diag_common import BIN_HEADER, per_bin  # noqa: E402


def scores(net, folder, split, records, cache):
    dataset = HandLocatorDataset(folder, split, net.image_size, net.grid, records=records, cache_dir=cache)
    with torch.no_grad():
        logits = locate(net, dataset, mirror_average=True)[3]
    labels = torch.tensor([GESTURES.index(r["gesture"]) for r in dataset.records])
    correct = (logits.argmax(1) == labels).tolist()
    cells = per_bin(correct, [r["distance_m"] for r in dataset.records])
    return (f"{split} ({len(correct)} records): {100 * sum(correct) / len(correct):.2f}% "
            f"(cross-entropy {F.cross_entropy(logits, labels).item():.3f}; {cells})")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("data", help="the folder whose train split the locator was trained on")
    p.add_argument("locator")
    p.add_argument("--count", type=int, default=2000)
    p.add_argument("--val-data", help="the folder with the val split (default: DATA)")
    p.add_argument("--cache", default="/tmp/urgr-fit-cache", help="crop cache for the train records")
    p.add_argument("--threads", type=int, default=2)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    net, _ = load_hand_checkpoint(args.locator, "hand_locator")
    net.eval()
    train = select_split(read_labels(args.data), "train")[:args.count]
    print(f"{args.locator}: guess, then per bin {BIN_HEADER}")
    print("  " + scores(net, args.data, "train", train, args.cache))
    val_data = args.val_data or args.data
    print("  " + scores(net, val_data, "val", select_split(read_labels(val_data), "val"), args.cache))


if __name__ == "__main__":
    main()
