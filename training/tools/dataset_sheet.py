#!/usr/bin/python3
"""Contact sheet of classifier inputs exactly as training sees them: GestureDataset items (crop rule,
resize, augmentation on the train split) with the normalisation undone, labelled with gesture, arm
(or the NONE pose) and distance. One row per gesture, or random samples with --mixed. Use it before
a long run to check that the gesture is visible and the label right (docs/EXPERIMENTS.md section 1).

  /usr/bin/python3 -m training.tools.dataset_sheet --data DATASET --split train --out sheet.png \
      [--distance 2 10] [--size 96] [--columns 8] [--mixed 36] [--epoch 0]
"""
import argparse

import cv2
import numpy as np

from training.urgr_train import GESTURES
from training.urgr_train.dataset import GestureDataset
from training.urgr_train.preprocess import to_image

TILE = 144


def tile(dataset, index):
    record = dataset.records[index]
    item = dataset[index]
    image = cv2.resize(to_image(item["image"]), (TILE, TILE), interpolation=cv2.INTER_NEAREST)
    text = f"{GESTURES[item['label']][:11]} {record.get('arm') or record.get('none_pose') or '-'} {record['distance_m']:.1f}m"
    cv2.putText(image, text, (2, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (0, 0, 0), 3)
    cv2.putText(image, text, (2, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (255, 255, 255), 1)
    return image


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True, help="dataset folder with labels.jsonl")
    parser.add_argument("--split", default="train", help="augmentation is on for 'train', as in training")
    parser.add_argument("--out", required=True, help="PNG to write")
    parser.add_argument("--size", type=int, default=96, help="classifier input size")
    parser.add_argument("--distance", type=float, nargs=2, default=[0.0, float("inf")], metavar=("MIN", "MAX"))
    parser.add_argument("--columns", type=int, default=8, help="samples per gesture row")
    parser.add_argument("--mixed", type=int, default=0, help="N random samples in rows of 6 instead of rows per gesture")
    parser.add_argument("--epoch", type=int, default=0, help="augmentation draw")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    dataset = GestureDataset(args.data, args.split, args.size, augment=args.split == "train", seed=args.seed)
    dataset.set_epoch(args.epoch)
    low, high = args.distance
    in_range = [i for i, r in enumerate(dataset.records) if low <= r["distance_m"] < high]
    if not in_range:
        raise SystemExit(f"dataset_sheet: no {args.split} records at {low}-{high} m in {args.data}")
    rng = np.random.default_rng(args.seed)
    if args.mixed:
        picks = rng.choice(in_range, min(args.mixed, len(in_range)), replace=False)
        tiles = [tile(dataset, int(i)) for i in picks]
        tiles += [np.zeros_like(tiles[0])] * (-len(tiles) % 6)
        rows = [np.hstack(tiles[k:k + 6]) for k in range(0, len(tiles), 6)]
    else:
        rows = []
        for gesture in GESTURES:
            of_gesture = [i for i in in_range if dataset.records[i]["gesture"] == gesture]
            picks = rng.choice(of_gesture, min(args.columns, len(of_gesture)), replace=False) if of_gesture else []
            tiles = [tile(dataset, int(i)) for i in picks]
            tiles += [np.zeros((TILE, TILE, 3), np.uint8)] * (args.columns - len(tiles))
            rows.append(np.hstack(tiles))
    if not cv2.imwrite(args.out, np.vstack(rows)):
        raise SystemExit(f"dataset_sheet: cannot write {args.out}")
    print(args.out)


if __name__ == "__main__":
    main()
