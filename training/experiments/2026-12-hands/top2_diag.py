#!/usr/bin/python3
"""Diagnostic (session 5): would a locator that proposes two places find the hand more often? For
each val gesture record, the window-mean point (radius R) of the heat map's peak, and the same point
of the map without the cells within SEP cells of that peak (the second peak); the share of records with the labelled hand
centre within a quarter of the hand crop's side of the first point, and of either.
Usage: top2_diag.py LOCATOR.pt DATA CACHE [--side 0.45] [--radius 2] [--sep 3]"""
import argparse
import math
import os
import sys

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from urgr_train.engine import validation_loader  # noqa: E402
from urgr_train.hand_dataset import HandLocatorDataset, hand_centre, heat_peak_point  # noqa: E402
from urgr_train.hand_stage import HIT_RADIUS, load_hand_checkpoint  # noqa: E402


def main():
    p = argparse.ArgumentParser()
    for name in ("locator", "data", "cache"):
        p.add_argument(name)
    p.add_argument("--split", default="val")
    p.add_argument("--side", type=float, default=0.45)
    p.add_argument("--radius", type=int, default=2)
    p.add_argument("--sep", type=int, default=3)
    args = p.parse_args()
    torch.set_num_threads(1)
    net, _ = load_hand_checkpoint(args.locator, "hand_locator")
    g = net.grid
    ds = HandLocatorDataset(args.data, args.split, net.image_size, g, cache_dir=args.cache, cache_workers=1)
    rows, cols = torch.meshgrid(torch.arange(g), torch.arange(g), indexing="ij")
    first = either = total = 0
    second_share = []
    with torch.no_grad():
        for batch in validation_loader(ds, 64, 0):
            heat, _, _ = net(batch["image"])
            for k in range(heat.shape[0]):
                record = ds.records[int(batch["index"][k])]
                true = hand_centre(record)
                if true is None:
                    continue
                rect = batch["rect"][k].tolist()
                h = heat[k]
                r0, c0 = divmod(int(torch.argmax(h)), g)
                far = (torch.maximum((rows - r0).abs(), (cols - c0).abs()) > args.sep).flatten()
                masked = torch.where(far, h, torch.full_like(h, -float("inf")))
                second_cell = int(torch.argmax(masked))
                # the second point: the same rule on the map without the first peak's neighbourhood
                points = [heat_peak_point(h, rect, g, args.radius), heat_peak_point(masked, rect, g, args.radius)]
                radius = HIT_RADIUS * args.side * record["person_box"][3]
                hits = [math.hypot(x - true[0], y - true[1]) <= radius for x, y in points]
                total += 1
                first += hits[0]
                either += hits[0] or hits[1]
                p_all = torch.softmax(h, 0)
                second_share.append(float(p_all[second_cell] / p_all.max()))
    share = torch.tensor(second_share)
    print(f"{args.split}: {total} gesture records; hand within {HIT_RADIUS} x side of the first point "
          f"{first / total:.3f}, of either of two {either / total:.3f}; second peak / first peak probability "
          f"median {share.median():.3f}")


if __name__ == "__main__":
    main()
