#!/usr/bin/python3
"""Diagnostic (session 6): does the locator's gesture guess gain from looking where its own heat map
points? Today the guess is a linear map of the deep features mean-pooled over the whole person crop,
where the hand is about one cell of 36. Here the locator is frozen and linear heads are refitted on
(unaugmented) train-split features, then scored on val:
  global       the mean-pooled deep features (the shipped guess's input: the control);
  +deep-heat   and the deep features pooled with the heat map's softmax (pooled to their grid);
  +stem-heat   and the stem features (the heat map's own grid) pooled with the same weights;
  all          the three together.
Usage: heatpool_diag.py LOCATOR.pt DATA CACHE [--train-records N] [--epochs E]"""
import argparse
import os
import sys

import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from urgr_train import GESTURES  # noqa: E402
from urgr_train.engine import validation_loader  # noqa: E402
from urgr_train.hand_dataset import HandLocatorDataset  # noqa: E402
from urgr_train.hand_stage import load_hand_checkpoint  # noqa: E402


def pooled_features(locator, dataset):
    """(global [N, D], deep-heat [N, D], stem-heat [N, S], labels [N]) in record order."""
    g, out = locator.grid, {"global": [], "deep": [], "stem": []}
    with torch.no_grad():
        for batch in validation_loader(dataset, 64, 0):
            f = locator.stem(batch["image"])
            weights = F.softmax(torch.flatten(locator.heat(f), 1), 1).view(-1, 1, g, g)
            deep = locator.deep(f)
            coarse = F.adaptive_avg_pool2d(weights, deep.shape[-2:])
            coarse = coarse / coarse.sum((2, 3), keepdim=True)
            out["global"].append(deep.mean((2, 3)))
            out["deep"].append((deep * coarse).sum((2, 3)))
            out["stem"].append((f * weights).sum((2, 3)))
    labels = torch.tensor([GESTURES.index(r["gesture"]) for r in dataset.records])
    return {k: torch.cat(v) for k, v in out.items()}, labels


def fit_linear(x, y, epochs, seed=0):
    """A linear softmax head by AdamW on standardised inputs; returns a scoring function."""
    torch.manual_seed(seed)
    mean, std = x.mean(0), x.std(0).clamp_min(1e-6)
    layer = torch.nn.Linear(x.shape[1], len(GESTURES))
    optimiser = torch.optim.AdamW(layer.parameters(), lr=0.01, weight_decay=1e-4)
    xs = (x - mean) / std
    for _ in range(epochs):
        order = torch.randperm(len(y))
        for start in range(0, len(y), 256):
            idx = order[start:start + 256]
            optimiser.zero_grad()
            F.cross_entropy(layer(xs[idx]), y[idx]).backward()
            optimiser.step()
    return lambda z: layer((z - mean) / std).argmax(1)


def main():
    p = argparse.ArgumentParser()
    for name in ("locator", "data", "cache"):
        p.add_argument(name)
    p.add_argument("--train-records", type=int, default=0, help="first N train records (0: all)")
    p.add_argument("--epochs", type=int, default=30)
    args = p.parse_args()
    torch.set_num_threads(1)
    locator, _ = load_hand_checkpoint(args.locator, "hand_locator")
    locator.eval()
    val = HandLocatorDataset(args.data, "val", locator.image_size, locator.grid, cache_dir=args.cache, cache_workers=1)
    train = HandLocatorDataset(args.data, "train", locator.image_size, locator.grid, cache_dir=args.cache,
                               cache_workers=1)
    if args.train_records:
        train.records = train.records[: args.train_records]
    (vx, vy), (tx, ty) = pooled_features(locator, val), pooled_features(locator, train)
    with torch.no_grad():
        shipped = (locator.cls(vx["global"]).argmax(1) == vy).float().mean()
    print(f"val {len(vy)}, train {len(ty)} records; the shipped guess head on val: {shipped:.4f}")
    sets = {"global": ["global"], "+deep-heat": ["global", "deep"], "+stem-heat": ["global", "stem"],
            "all": ["global", "deep", "stem"]}
    for name, keys in sets.items():
        predict = fit_linear(torch.cat([tx[k] for k in keys], 1), ty, args.epochs)
        with torch.no_grad():
            train_acc = (predict(torch.cat([tx[k] for k in keys], 1)) == ty).float().mean()
            val_acc = (predict(torch.cat([vx[k] for k in keys], 1)) == vy).float().mean()
        print(f"  {name:<11} train {train_acc:.4f}  val {val_acc:.4f}")


if __name__ == "__main__":
    main()
