#!/usr/bin/python3
"""Session 14's question: does a backbone pretrained on real people (the shipped person detector,
NanoDet trained on COCO) carry gesture information that the from-scratch locator, trained on 50k
synthetic crops, has to learn from nothing?

This script runs the detector's backbone and feature pyramid (frozen, OpenCV DNN) on the person
crop of every record (the runtime's crop rule, at --size px, the detector's own normalisation) and
writes the feature maps of three levels to DIR/<split>.npz: views x records x C x H x W in float16.
View 0 is the plain crop, view 1 its mirror image; with --augmented-views K, K more views drawn as
train_hand.py's augmentation draws them (box jitter, flip, brightness/contrast), one seed per view.
pretrained_head.py trains a small head on them.

  /usr/bin/python3 training/experiments/2026-12-pretrained/extract_features.py \
      --data /work/data/synth --split val --out /work/runs/pre128
"""
import argparse
import json
import os
import sys
import time

import cv2
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", ".."))
from urgr_train import GESTURES  # noqa: E402
from urgr_train.crop import DEFAULT_A, crop_person, crop_rect  # noqa: E402
from urgr_train.dataset import Augmenter, load_image, read_labels, select_split  # noqa: E402
from urgr_train.hand_dataset import hand_centre  # noqa: E402

REPO = os.path.join(HERE, "..", "..", "..")
# Tensors of models/person_detector.onnx: the backbone's stride-8/16/32 outputs (before the feature
# pyramid) and the pyramid's stride-8 sum (after it). finetune.py's OnnxTrunk reads the same ones;
# OpenCV names a node's output OPENCV_PREFIX + the tensor's name.
_P = "PartitionedCall/onnx_tf_prefix_"
TENSORS = {"s8": _P + "Concat_27", "s16": _P + "Concat_42", "s32": _P + "Concat_62", "fpn8": _P + "Add_107"}
OPENCV_PREFIX = "onnx_node_output_0!"


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True)
    p.add_argument("--split", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--size", type=int, default=128, help="person crop side (a multiple of 32)")
    p.add_argument("--levels", default="s16,s32,fpn8")
    p.add_argument("--augmented-views", type=int, default=0)
    p.add_argument("--limit", type=int, default=0, help="first N records only (0 = all)")
    p.add_argument("--model", default=os.path.join(REPO, "models", "person_detector.onnx"))
    p.add_argument("--sidecar", default=os.path.join(REPO, "models", "person_detector.json"))
    p.add_argument("--batch", type=int, default=32)
    p.add_argument("--threads", type=int, default=2)
    args = p.parse_args()
    if args.size % 32:
        raise SystemExit(f"--size must be a multiple of 32, got {args.size}")
    levels = args.levels.split(",")
    unknown = [lv for lv in levels if lv not in TENSORS]
    if unknown:
        raise SystemExit(f"--levels: unknown {unknown}; known {sorted(TENSORS)}")
    side = json.load(open(args.sidecar))["input"]
    mean, std = np.array(side["mean"], np.float32), np.array(side["std"], np.float32)
    if side["color_order"] != "BGR":
        raise SystemExit("the detector's sidecar asks for another colour order than this script feeds")

    records = select_split(read_labels(args.data), args.split)
    if args.limit:
        records = records[:args.limit]
    cv2.setNumThreads(args.threads)
    net = cv2.dnn.readNetFromONNX(args.model)
    names = [OPENCV_PREFIX + TENSORS[lv] for lv in levels]
    views = 2 + args.augmented_views
    augment = Augmenter(True)
    out = None
    # per view and record: the crop rectangle in frame pixels and whether the crop was mirrored, so
    # that the head's trainer can place the labelled hand on the feature grid (hand_dataset.heat_target)
    rects = np.zeros((views, len(records), 4), np.float32)
    flips = np.zeros((views, len(records)), bool)
    t0 = time.time()
    for start in range(0, len(records), args.batch):
        chunk = records[start:start + args.batch]
        images = [load_image(args.data, r["image"], r) for r in chunk]
        for v in range(views):
            crops = []
            for i, (r, im) in enumerate(zip(chunk, images)):
                box = r["person_box"]
                if v >= 2:
                    rng = np.random.default_rng([v, start + i])
                    box = augment.jitter_box(box, rng)
                crop = crop_person(im, box, args.size, args.size, DEFAULT_A)
                rects[v, start + i] = crop_rect(box, im.shape[1], im.shape[0], DEFAULT_A)
                if v == 1 or (v >= 2 and augment.draw_flip(rng)):
                    crop = cv2.flip(crop, 1)
                    flips[v, start + i] = True
                if v >= 2:
                    crop = augment.photometric_jitter(crop, rng)
                crops.append((crop.astype(np.float32) - mean) / std)
            blob = np.stack(crops).transpose(0, 3, 1, 2).copy()
            net.setInput(blob)
            feats = net.forward(names)
            if out is None:
                out = {lv: np.zeros((views, len(records)) + f.shape[1:], np.float16) for lv, f in zip(levels, feats)}
            for lv, f in zip(levels, feats):
                out[lv][v, start:start + len(chunk)] = f.astype(np.float16)
        if start // args.batch % 20 == 0:
            print(f"{args.split}: {start + len(chunk)}/{len(records)} records, {time.time() - t0:.0f} s", flush=True)
    os.makedirs(args.out, exist_ok=True)
    labels = np.array([GESTURES.index(r["gesture"]) for r in records], np.int64)
    distance = np.array([float(r["distance_m"]) for r in records], np.float32)
    hand = np.array([hand_centre(r) or (np.nan, np.nan) for r in records], np.float32)
    path = os.path.join(args.out, f"{args.split}.npz")
    np.savez(path + ".tmp.npz", labels=labels, distance=distance, size=args.size, rects=rects, flips=flips,
             hand_centre=hand, **out)
    os.replace(path + ".tmp.npz", path)
    print(json.dumps({"out": path, "records": len(records), "views": views,
                      "shapes": {lv: list(out[lv].shape) for lv in levels}, "seconds": round(time.time() - t0, 1)}))


if __name__ == "__main__":
    main()
