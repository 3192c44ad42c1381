#!/usr/bin/python3
"""Experiment (December 2026, 'hand stage'): decode every record of a split once and keep, per
record, the crop-rule region of the person box stretched to SIZE x SIZE (as the runtime stretches
it), plus the numbers the hand-stage experiments need (crop rectangle, hand centre, label...).
Writes OUT/<split>.u8 (N x SIZE x SIZE x 3, memory-mapped) and OUT/<split>.json.
Usage: build_arrays.py --data DIR --out DIR --split train [--size 192] [--limit N]"""
import argparse, json, os, sys, time
import cv2
import numpy as np
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", ".."))
from urgr_train import GESTURES
from urgr_train.crop import crop_rect
from urgr_train.dataset import read_labels, select_split

p = argparse.ArgumentParser()
p.add_argument("--data", required=True); p.add_argument("--out", required=True)
p.add_argument("--split", required=True); p.add_argument("--size", type=int, default=192)
p.add_argument("--limit", type=int, default=0)
args = p.parse_args()
cv2.setNumThreads(1)
records = select_split(read_labels(args.data), args.split)
if args.limit:
    records = records[:args.limit]
n, s = len(records), args.size
os.makedirs(args.out, exist_ok=True)
pixels = np.lib.format.open_memmap(os.path.join(args.out, f"{args.split}.npy"), "w+", np.uint8, (n, s, s, 3))
meta, t0 = [], time.time()
for i, r in enumerate(records):
    image = cv2.imread(os.path.join(args.data, r["image"]), cv2.IMREAD_COLOR)
    x0, y0, w, h = crop_rect(r["person_box"], image.shape[1], image.shape[0])
    region = image[y0:y0 + h, x0:x0 + w]
    flag = cv2.INTER_AREA if (w > s and h > s) else cv2.INTER_LINEAR
    pixels[i] = cv2.resize(region, (s, s), interpolation=flag)
    hb = r.get("hand_box")
    meta.append({"label": GESTURES.index(r["gesture"]), "distance": r["distance_m"], "arm": r.get("arm"),
                 "rect": [x0, y0, w, h], "box": r["person_box"],
                 "hand": None if not hb else [hb[0] + hb[2] / 2, hb[1] + hb[3] / 2, max(hb[2], hb[3])],
                 "edge_cases": r.get("edge_cases", []), "seed": r["seed"]})
    if i % 2000 == 0:
        print(f"{args.split}: {i}/{n} {time.time() - t0:.0f} s", flush=True)
pixels.flush()
json.dump({"size": s, "records": meta}, open(os.path.join(args.out, f"{args.split}.json"), "w"))
print(f"{args.split}: {n} records in {time.time() - t0:.0f} s")
