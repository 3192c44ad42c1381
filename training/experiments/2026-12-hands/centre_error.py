#!/usr/bin/python3
"""How far the located hand centre is from the labelled one, in units of the hand crop's side, for
the runtime's arg-max cell centre and for sub-cell refinements of the peak (session 5).

  /usr/bin/python3 centre_error.py LOCATOR DATA CACHE [--split val] [--side 0.45]"""
import argparse
import math
import os
import sys

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from urgr_train.engine import validation_loader  # noqa: E402
from urgr_train.hand_dataset import HandLocatorDataset, hand_centre  # noqa: E402
from urgr_train.hand_stage import load_hand_checkpoint  # noqa: E402


def refine(heat, grid, how):
    """(col, row) in cell units (0..grid) of the peak of one G*G logit map."""
    k = int(torch.argmax(heat))
    r, c = divmod(k, grid)
    if how == "argmax":
        return c + 0.5, r + 0.5
    p = F.softmax(heat, 0).view(grid, grid)
    if how.startswith("window"):
        w = int(how[6:])
        r0, r1, c0, c1 = max(0, r - w), min(grid, r + w + 1), max(0, c - w), min(grid, c + w + 1)
        patch = p[r0:r1, c0:c1]
        ys, xs = torch.meshgrid(torch.arange(r0, r1) + 0.5, torch.arange(c0, c1) + 0.5, indexing="ij")
        s = patch.sum()
        return float((patch * xs).sum() / s), float((patch * ys).sum() / s)
    if how == "parabola":  # per axis, on the log-probabilities of the peak and its two neighbours
        def offset(before, peak, after):  # the vertex of the parabola through three samples
            d = before - 2 * peak + after
            return 0.0 if d >= 0 else float(max(-0.5, min(0.5, 0.5 * (before - after) / d)))
        lp = torch.log(p.clamp_min(1e-12))
        dx = offset(lp[r, c - 1], lp[r, c], lp[r, c + 1]) if 0 < c < grid - 1 else 0.0
        dy = offset(lp[r - 1, c], lp[r, c], lp[r + 1, c]) if 0 < r < grid - 1 else 0.0
        return c + 0.5 + dx, r + 0.5 + dy
    raise ValueError(how)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("locator"), p.add_argument("data"), p.add_argument("cache")
    p.add_argument("--split", default="val")
    p.add_argument("--side", type=float, default=0.45)
    args = p.parse_args()
    torch.set_num_threads(1)
    net, _ = load_hand_checkpoint(args.locator, "hand_locator")
    ds = HandLocatorDataset(args.data, args.split, net.image_size, net.grid, cache_dir=args.cache, cache_workers=1)
    methods = ["argmax", "window1", "window2", "parabola"]
    errors = {m: [] for m in methods}
    dist = []
    with torch.no_grad():
        for batch in validation_loader(ds, 64, 0):
            heat, _, _ = net(batch["image"])
            for k in range(heat.shape[0]):
                rec = ds.records[int(batch["index"][k])]
                true = hand_centre(rec)
                if true is None:
                    continue
                x0, y0, w, h = batch["rect"][k].tolist()
                side = args.side * rec["person_box"][3]
                for m in methods:
                    u, v = refine(heat[k], net.grid, m)
                    errors[m].append(math.hypot(x0 + u / net.grid * w - true[0], y0 + v / net.grid * h - true[1]) / side)
                dist.append(rec["distance_m"])
    dist = np.array(dist)
    print(f"{args.split}: {len(dist)} records with a hand; error in units of the hand crop side ({args.side} x box h)")
    print("method     median   p75    p90   <=0.05  <=0.1  <=0.25 | median by distance 2-10/10-20/20-28 m")
    for m in methods:
        e = np.array(errors[m])
        bins = [np.median(e[(dist >= a) & (dist < b)]) for a, b in ((2, 10), (10, 20), (20, 28.1))]
        print(f"{m:9s} {np.median(e):6.3f} {np.percentile(e, 75):6.3f} {np.percentile(e, 90):6.3f}  "
              f"{(e <= 0.05).mean():6.3f} {(e <= 0.1).mean():6.3f} {(e <= 0.25).mean():6.3f} | "
              + " / ".join(f"{b:.3f}" for b in bins))


if __name__ == "__main__":
    main()
