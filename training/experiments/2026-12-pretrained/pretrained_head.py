#!/usr/bin/python3
"""A gesture head on the frozen person-detector features of extract_features.py (session 14).

Trains on DIR/train.npz (one view per record per epoch, drawn at random) and reports val accuracy
per distance bin for the plain view, the mirror view and their mean (the runtime's mirror read).
Nothing here is shipped; it measures whether pretrained features beat the from-scratch locator's
person-crop guess on the same val records.

  /usr/bin/python3 training/experiments/2026-12-pretrained/pretrained_head.py --features /work/runs/pre128 \
      --out /work/runs/pre128/head
"""
import argparse
import json
import os
import sys
import time

import numpy as np
import torch
from torch import nn

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "2026-12-hands"))
from diag_common import BIN_HEADER, per_bin  # noqa: E402

sys.path.insert(0, os.path.join(HERE, "..", ".."))
from urgr_train.hand_dataset import heat_target  # noqa: E402


class Head(nn.Module):
    """Each level to `width` channels at the stride-16 grid, summed, two 3x3 convs, mean+max pool."""

    def __init__(self, channels, width, dropout):
        super().__init__()
        self.levels = sorted(channels)
        self.proj = nn.ModuleDict()
        for lv in self.levels:
            stride = {"s8": 2, "fpn8": 2}.get(lv, 1)
            self.proj[lv] = nn.Sequential(nn.BatchNorm2d(channels[lv]),
                                          nn.Conv2d(channels[lv], width, 3 if stride == 2 else 1, stride,
                                                    1 if stride == 2 else 0, bias=False))
        self.trunk = nn.Sequential(
            nn.BatchNorm2d(width), nn.ReLU(inplace=True),
            nn.Conv2d(width, width, 3, 1, 1, bias=False), nn.BatchNorm2d(width), nn.ReLU(inplace=True),
            nn.Conv2d(width, width, 3, 1, 1, bias=False), nn.BatchNorm2d(width), nn.ReLU(inplace=True))
        self.drop = nn.Dropout(dropout)
        # where the gesturing hand is, on the trunk's grid (an auxiliary loss, as the locator's heat
        # map); its softmax also pools the trunk as a third summary beside the mean and the max
        self.heat = nn.Conv2d(width, 1, 1)
        self.fc = nn.Linear(3 * width, 6)

    def forward(self, feats):
        x = None
        for lv in self.levels:
            y = self.proj[lv](feats[lv])
            if lv == "s32":
                y = nn.functional.interpolate(y, scale_factor=2, mode="nearest")
            x = y if x is None else x + y
        x = self.trunk(x)
        heat = self.heat(x).flatten(1)
        attention = heat.softmax(1).unsqueeze(1)
        at_hand = (x.flatten(2) * attention).sum(2)
        pooled = torch.cat([x.mean((2, 3)), x.amax((2, 3)), at_hand], 1)
        return self.fc(self.drop(pooled)), heat


def load(path, levels):
    z = np.load(path)
    return {lv: z[lv] for lv in levels}, z["labels"], z["distance"], z


def heat_targets(z, grid):
    """[views, N, grid*grid] targets and [views, N] has-target flags (hand_dataset.heat_target on
    each view's crop rectangle and mirror flag)."""
    views, n = z["flips"].shape
    targets = torch.zeros(views, n, grid * grid)
    has = torch.zeros(views, n, dtype=torch.bool)
    for v in range(views):
        for i in range(n):
            c = z["hand_centre"][i]
            centre = None if np.isnan(c[0]) else (float(c[0]), float(c[1]))
            targets[v, i], has[v, i] = heat_target(centre, tuple(z["rects"][v, i]), grid, bool(z["flips"][v, i]))
    return targets, has


def batch(feats, view, idx):
    return {lv: torch.from_numpy(f[view, idx].astype(np.float32)) for lv, f in feats.items()}


def predict(model, feats, view, n, bs=256):
    model.eval()
    out = []
    with torch.no_grad():
        for s in range(0, n, bs):
            idx = np.arange(s, min(n, s + bs))
            out.append(model(batch(feats, view, idx))[0])
    return torch.cat(out)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--features", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--levels", default="s16,s32,fpn8")
    p.add_argument("--width", type=int, default=192)
    p.add_argument("--dropout", type=float, default=0.3)
    p.add_argument("--epochs", type=int, default=12)
    p.add_argument("--lr", type=float, default=0.002)
    p.add_argument("--weight-decay", type=float, default=0.05)
    p.add_argument("--batch", type=int, default=64)
    p.add_argument("--heat-weight", type=float, default=1.0, help="weight of the hand heat-map loss (0 = none)")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    levels = args.levels.split(",")
    tr, ytr, _, ztr = load(os.path.join(args.features, "train.npz"), levels)
    va, yva, dva, _ = load(os.path.join(args.features, "val.npz"), levels)
    views, n = tr[levels[0]].shape[:2]
    model = Head({lv: tr[lv].shape[2] for lv in levels}, args.width, args.dropout)
    opt = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=args.weight_decay)
    steps = args.epochs * (n // args.batch)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=args.lr, total_steps=steps, pct_start=0.05)
    ytr_t = torch.from_numpy(ytr)
    grid = model(batch(tr, 0, np.arange(2)))[1].shape[1]
    heat_t, has_t = heat_targets(ztr, int(round(grid ** 0.5)))
    os.makedirs(args.out, exist_ok=True)
    log = []
    t0 = time.time()
    for epoch in range(args.epochs):
        model.train()
        order = rng.permutation(n)
        vsel = rng.integers(0, views, n)
        total = 0.0
        for b in range(n // args.batch):
            idx = np.sort(order[b * args.batch:(b + 1) * args.batch])
            # one view per batch keeps the memmap reads contiguous per level; views differ per epoch
            v = int(vsel[idx[0]])
            logits, heat = model(batch(tr, v, idx))
            loss = nn.functional.cross_entropy(logits, ytr_t[idx])
            has = has_t[v, idx]
            if args.heat_weight > 0 and has.any():
                soft = -(heat_t[v, idx][has] * heat[has].log_softmax(1)).sum(1).mean()
                loss = loss + args.heat_weight * soft
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            total += float(loss)
        plain = predict(model, va, 0, len(yva))
        mirror = predict(model, va, 1, len(yva))
        acc = {k: float((l.argmax(1).numpy() == yva).mean()) for k, l in
               (("plain", plain), ("mirror", mirror), ("mean", plain + mirror))}
        log.append({"epoch": epoch + 1, "train_loss": total / (n // args.batch), **acc,
                    "seconds": round(time.time() - t0)})
        print(json.dumps(log[-1]), flush=True)
    torch.save({"model": model.state_dict(), "args": vars(args), "log": log}, os.path.join(args.out, "last.pt"))
    pred = (plain + mirror).argmax(1).numpy()
    print(BIN_HEADER)
    print("pretrained head, mirror mean:", per_bin(pred == yva, dva))
    json.dump(log, open(os.path.join(args.out, "log.json"), "w"), indent=1)


if __name__ == "__main__":
    main()
