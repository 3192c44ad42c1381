#!/usr/bin/python3
"""Build (or check) the crop cache of dataset splits, so that training and evaluation decode every
frame once instead of once per epoch (urgr_train/crop_cache.py documents the format).

  /usr/bin/python3 -m training.cache_crops --data DATASET --cache CACHE --split train val test

train_gvit.py / train_hqnet.py / evaluate.py --cache DIR use (and build, when missing or stale) the
same caches; building them first here keeps the build out of a DDP run and spreads it over --workers.
A cache is selected by a hash of the split's labels, the image files' sizes and times, --crop-a and
--image-size: after any change a fresh one is built and the stale one removed.
"""
import argparse
import time

from training.urgr_train.crop_cache import CropCache
from training.urgr_train.dataset import Augmenter, read_labels, select_split
from training.urgr_train.models import DEFAULT_GVIT


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True, help="dataset folder with labels.jsonl")
    parser.add_argument("--cache", required=True, metavar="DIR", help="cache folder (one sub-folder per split)")
    parser.add_argument("--split", nargs="+", default=["train", "val", "test"], help="splits to cache")
    parser.add_argument("--crop-a", type=float, default=6.5, help="crop rule: margin = diag / a on every side")
    parser.add_argument("--image-size", type=int, default=DEFAULT_GVIT["image_size"],
                        help="net input size (the HQ-Net targets are stored at it)")
    parser.add_argument("--workers", type=int, default=2, help="decoding processes")
    args = parser.parse_args(argv)
    records = read_labels(args.data)
    for split in args.split:
        chosen = select_split(records, split)
        if not chosen:
            raise SystemExit(f"cache_crops: {args.data} has no records with split {split!r}")
        started = time.time()
        cache = CropCache.open(args.cache, args.data, chosen, split, args.crop_a, Augmenter.BOX_JITTER,
                               args.image_size, workers=args.workers)
        print(f"{split}: {cache.path} ({cache.meta['records']} records, "
              f"{cache.meta['region_bytes'] / 2 ** 20:.0f} MiB, ready in {time.time() - started:.1f} s)")


if __name__ == "__main__":
    main()
