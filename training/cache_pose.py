#!/usr/bin/python3
"""Compute the frozen body-pose net's keypoints once per record (urgr_train/pose_cache.py documents
the format), so that a classifier reading the pose does not run the pose net every epoch.

  /usr/bin/python3 -m training.cache_pose --data DATASET [--split train val] [--model models/pose_estimator.onnx]

Resumes: records already cached are skipped. One cache per pose model and crop (named by its sha256
and crop scale).
"""
import argparse
import time

from training.urgr_train import pose_cache
from training.urgr_train.dataset import read_labels, select_split


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True, help="dataset folder with labels.jsonl")
    parser.add_argument("--split", nargs="+", default=["all"], help="splits to cache (all: every record)")
    parser.add_argument("--model", default=pose_cache.DEFAULT_MODEL, help="the pose net (its sidecar beside it)")
    parser.add_argument("--save-every", type=int, default=500, help="records between saves")
    args = parser.parse_args(argv)
    records = read_labels(args.data)
    chosen = []
    for split in args.split:
        part = records if split == "all" else select_split(records, split)
        if not part:
            raise SystemExit(f"cache_pose: {args.data} has no records with split {split!r}")
        chosen += part
    started = time.time()
    path, computed = pose_cache.build(args.data, chosen, args.model, args.save_every)
    print(f"{path}: {computed} computed in {time.time() - started:.1f} s, {len(pose_cache.load(args.data, args.model))} cached")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
