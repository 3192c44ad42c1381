#!/usr/bin/python3
"""Diagnostic (session 12): would an ensemble of locators trained apart (e.g. the shipped one and
hand28, the same recipe from scratch on other records) guess the gesture better than either? Each
locator's person-crop guess under the mirror read (as the shipped classifier reads it), and the guess
of the mean of their softmax probabilities, overall and per distance bin, with the paired count of
samples the ensemble gets right that the first locator misses and the other way round. Only the
guess: the hand crop is left out (it adds 0.35 points on val to the shipped locator). An ensemble of
N locators costs N locators at run time.
Usage: ensemble_diag.py DATA CACHE LOCATOR [LOCATOR ...] [--split val]"""
import argparse
import os
import sys

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from urgr_train import GESTURES  # noqa: E402
from urgr_train.hand_dataset import HandLocatorDataset  # noqa: E402
from urgr_train.hand_stage import load_hand_checkpoint, locate  # noqa: E402
from diag_common import BIN_HEADER, paired, per_bin  # noqa: E402

def main():
    p = argparse.ArgumentParser()
    p.add_argument("data")
    p.add_argument("cache")
    p.add_argument("locators", nargs="+")
    p.add_argument("--split", default="val")
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    probabilities, dataset = [], None
    with torch.no_grad():
        for path in args.locators:
            net, _ = load_hand_checkpoint(path, "hand_locator")
            if dataset is None:
                dataset = HandLocatorDataset(args.data, args.split, net.image_size, net.grid, cache_dir=args.cache)
            probabilities.append(torch.softmax(locate(net.eval(), dataset, mirror_average=True)[3], 1))
    labels = torch.tensor([GESTURES.index(r["gesture"]) for r in dataset.records])
    distances = [r["distance_m"] for r in dataset.records]
    first = (probabilities[0].argmax(1) == labels).tolist()
    print(f"{args.split}: {len(labels)} samples; accuracy overall, then per bin "
          + BIN_HEADER)
    for path, prob in zip(args.locators, probabilities):
        correct = (prob.argmax(1) == labels).tolist()
        print(f"  {path}: {100 * sum(correct) / len(correct):.2f}%  ({per_bin(correct, distances)})")
    ensemble = (torch.stack(probabilities).mean(0).argmax(1) == labels).tolist()
    print(f"  ensemble (mean probability): {100 * sum(ensemble) / len(ensemble):.2f}%  "
          f"({per_bin(ensemble, distances)}); against the first: {paired(ensemble, first)}")


if __name__ == "__main__":
    main()
