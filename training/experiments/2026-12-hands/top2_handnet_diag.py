#!/usr/bin/python3
"""Diagnostic (session 6): can the hand-only net choose between the locator's two places? top2_diag.py
showed the hand near the first or the second heat-map peak in 88.0% of val gesture records (79.9%
near the first). Here the hand net classifies the crop at each place, and the late fusion with the
locator's person guess (logits = person + w x hand) takes the hand term from:
  first   the first place only (what ships);
  surer   the place whose hand-net softmax peak is higher;
  mean    the mean of the two places' hand logits;
  mass    the place's hand logits weighted by the heat map's probability near each place.
Scored on val per w, so that any choice is made on val before a test number is read.
Usage: top2_handnet_diag.py LOCATOR.pt HAND_CLASSIFIER.pt DATA CACHE [--radius 2] [--sep 3] [--split val]"""
import argparse
import os
import sys

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from urgr_train import GESTURES  # noqa: E402
from urgr_train.dataset import DISTANCE_BINS, distance_bin  # noqa: E402
from urgr_train.engine import validation_loader  # noqa: E402
from urgr_train.hand_dataset import HandClassifierDataset, HandLocatorDataset, heat_peak_point  # noqa: E402
from urgr_train.hand_stage import load_hand_checkpoint  # noqa: E402

WEIGHTS = (0.0, 0.25, 0.5, 0.75, 1.0, 1.5)


def two_places(locator, dataset, radius, sep):
    """(first points, second points, heat mass near each [N, 2], features, person logits), record order."""
    g = locator.grid
    rows, cols = torch.meshgrid(torch.arange(g), torch.arange(g), indexing="ij")
    firsts, seconds, masses, features, person = [], [], [], [], []
    with torch.no_grad():
        for batch in validation_loader(dataset, 64, 0):
            heat, guess, feat = locator(batch["image"])
            for k in range(heat.shape[0]):
                h, rect = heat[k], batch["rect"][k].tolist()
                r0, c0 = divmod(int(torch.argmax(h)), g)
                near = (torch.maximum((rows - r0).abs(), (cols - c0).abs()) <= sep).flatten()
                masked = torch.where(near, torch.full_like(h, -float("inf")), h)
                firsts.append(heat_peak_point(h, rect, g, radius))
                seconds.append(heat_peak_point(masked, rect, g, radius))
                p = F.softmax(h, 0)
                r1, c1 = divmod(int(torch.argmax(masked)), g)
                near2 = (torch.maximum((rows - r1).abs(), (cols - c1).abs()) <= radius).flatten()
                near1 = (torch.maximum((rows - r0).abs(), (cols - c0).abs()) <= radius).flatten()
                masses.append([float(p[near1].sum()), float(p[near2 & ~near1].sum())])
            features.append(feat)
            person.append(guess)
    return (np.array(firsts), np.array(seconds), torch.tensor(masses), torch.cat(features), torch.cat(person))


def hand_logits(classifier, dataset):
    out = []
    with torch.no_grad():
        for batch in validation_loader(dataset, 64, 0):
            _, h = classifier(batch["hand"], batch["features"], with_aux=True)
            out.append(h)
    return torch.cat(out)


def main():
    p = argparse.ArgumentParser()
    for name in ("locator", "classifier", "data", "cache"):
        p.add_argument(name)
    p.add_argument("--radius", type=int, default=2)
    p.add_argument("--sep", type=int, default=3)
    p.add_argument("--split", default="val")
    args = p.parse_args()
    torch.set_num_threads(1)
    locator, _ = load_hand_checkpoint(args.locator, "hand_locator")
    classifier, state = load_hand_checkpoint(args.classifier, "hand_classifier")
    size, side = state["config"]["image_size"], state["hand_crop"]["side_over_box_height"]
    people = HandLocatorDataset(args.data, args.split, locator.image_size, locator.grid, cache_dir=args.cache,
                                cache_workers=1)
    first, second, mass, features, person = two_places(locator, people, args.radius, args.sep)
    hands = []
    for centres in (first, second):
        crops = HandClassifierDataset(args.data, args.split, size, side, (centres, features), records=people.records,
                                      cache_dir=args.cache, cache_workers=1)
        hands.append(hand_logits(classifier, crops))
    h1, h2 = hands
    labels = torch.tensor([GESTURES.index(r["gesture"]) for r in people.records])
    sure1, sure2 = F.softmax(h1, 1).max(1).values, F.softmax(h2, 1).max(1).values
    surer = torch.where((sure2 > sure1)[:, None], h2, h1)
    weights = mass / mass.sum(1, keepdim=True).clamp_min(1e-9)
    rules = {"first": h1, "surer": surer, "mean": (h1 + h2) / 2,
             "mass": weights[:, :1] * h1 + weights[:, 1:] * h2}
    bins = np.array([distance_bin(r["distance_m"]) for r in people.records], dtype=object)
    print(f"{args.split}: person guess {(person.argmax(1) == labels).float().mean():.4f}; hand-only at the first "
          f"place {(h1.argmax(1) == labels).float().mean():.4f}, the second {(h2.argmax(1) == labels).float().mean():.4f}, "
          f"either right {((h1.argmax(1) == labels) | (h2.argmax(1) == labels)).float().mean():.4f}; "
          f"surer-place hand-only {(surer.argmax(1) == labels).float().mean():.4f}")
    right_p, right_h = person.argmax(1) == labels, h1.argmax(1) == labels
    print(f"  complementarity at the first place: either right {(right_p | right_h).float().mean():.4f}, both "
          f"{(right_p & right_h).float().mean():.4f}, guess only {(right_p & ~right_h).float().mean():.4f}, "
          f"hand only {(~right_p & right_h).float().mean():.4f}")
    # A fusion fitted rather than searched: 6x6 linear maps of both log-softmaxes + bias, multinomial
    # logistic regression, 2-fold on val (each half scored by the map fitted on the other).
    inputs = torch.cat([F.log_softmax(person, 1), F.log_softmax(h1, 1)], 1)
    order = torch.randperm(len(labels), generator=torch.Generator().manual_seed(0))
    folds, fitted_right = (order[: len(order) // 2], order[len(order) // 2:]), torch.zeros(len(labels), dtype=torch.bool)
    for fit, score in (folds, folds[::-1]):
        layer = torch.nn.Linear(12, 6)
        optimiser = torch.optim.LBFGS(layer.parameters(), max_iter=200)

        def closure():
            optimiser.zero_grad()
            loss = F.cross_entropy(layer(inputs[fit]), labels[fit]) + 1e-3 * layer.weight.pow(2).sum()
            loss.backward()
            return loss

        optimiser.step(closure)
        with torch.no_grad():
            fitted_right[score] = layer(inputs[score]).argmax(1) == labels[score]
    print(f"  fitted linear fusion (2-fold on val): {fitted_right.float().mean():.4f}")
    for name, hand in rules.items():
        for w in WEIGHTS:
            right = ((person + w * hand).argmax(1) == labels).numpy()
            per_bin = " ".join(f"{right[bins == f'{lo}-{hi}'].mean():.3f}" for lo, hi in DISTANCE_BINS)
            print(f"  {name:<6} w={w:<4} all {right.mean():.4f} | per bin {per_bin}")


if __name__ == "__main__":
    main()
