#!/usr/bin/python3
"""Would a lower person-detector threshold find more users without inventing people? Two measurements
(models/README.md 'End to end on single frames', docs/EXPERIMENTS.md section 5):

  recall  the best score the shipped detector gives the labelled person of each record of a generated
          split (full frame at the sidecar's input, decoded as scripts/reference_pipeline.py does; no
          tiles), so the share found at each threshold, by person height and by background;
  photos  false boxes on real photographs without people: random 4:3 views of the generator's photo
          backdrops (training/synth/backgrounds.py PHOTOS, all splits), each searched by urgr_image
          (full frame + all 9 zoomed tiles, as a still scene is) at the lowest threshold, counted at
          each threshold. Every box there is a false alarm (a contact sheet of those at or above
          the highest threshold is written to check that by eye).

  still   a clip dataset for urgr_eval --sequence --behavior: each photo view on which `photos` found a
          box at or above --min-score, shown for --clip-frames frames with fresh sensor noise (Gaussian,
          --noise grey levels) and JPEG each frame, labelled NONE: does the robot act on a still scene?
          --gap-frames N puts N blank frames after each view, so that no identity lasts from one to the next.

  /usr/bin/python3 -m scripts.detector_threshold_study recall --data DATA --split test --out DIR
  /usr/bin/python3 -m scripts.detector_threshold_study photos --urgr-image build-urgr/devel/lib/urgr/urgr_image --out DIR
  /usr/bin/python3 -m scripts.detector_threshold_study still --out DIR   (after photos, same DIR; writes DIR/still)
"""
import argparse
import collections
import json
import os
import random
import subprocess
import sys

import cv2
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
from scripts.reference_pipeline import Detector
from training.urgr_train.crop import box_iou


def share_table(groups, thresholds):
    lines = ["| group | records | " + " | ".join(f">= {t:g}" for t in thresholds) + " |",
             "|---|---|" + "---|" * len(thresholds)]
    for name, scores in groups:
        lines.append(f"| {name} | {len(scores)} | " +
                     " | ".join(f"{100.0 * sum(s >= t for s in scores) / len(scores):.1f}%" for t in thresholds) + " |")
    return "\n".join(lines)


def recall(args, thresholds):
    cv2.setNumThreads(args.threads)
    detector = Detector(args.detector, score_threshold=min(thresholds))
    rows = []
    with open(os.path.join(args.data, "labels.jsonl")) as labels:
        records = [json.loads(line) for line in labels]
    records = [r for r in records if r.get("split") == args.split and r.get("person_box")]
    if args.limit:
        records = records[:args.limit]
    if not records:
        raise SystemExit(f"detector_threshold_study: no {args.split} records with a person_box in {args.data}")
    for i, r in enumerate(records):
        image = cv2.imread(os.path.join(args.data, r["image"]))
        if image is None:
            raise SystemExit(f"detector_threshold_study: cannot read {r['image']}")
        found = detector(image)
        best = max([s for box, s in found if box_iou(box, r["person_box"]) >= 0.5], default=0.0)
        rows.append({"image": r["image"], "best": best, "height_px": r["person_box"][3],
                     "background": "/".join(r["background"].split("/")[:2]),
                     "others": [s for box, s in found if box_iou(box, r["person_box"]) < 0.5]})
        if (i + 1) % 500 == 0:
            print(f"{i + 1} of {len(records)}", file=sys.stderr, flush=True)
    with open(os.path.join(args.out, "recall.jsonl"), "w") as f:
        for row in rows:
            f.write(json.dumps(row) + "\n")
    by_height = collections.defaultdict(list)
    by_background = collections.defaultdict(list)
    for row in rows:
        by_height[min(row["height_px"] // 32, 7) * 32].append(row["best"])
        by_background[row["background"]].append(row["best"])
    groups = [("all", [row["best"] for row in rows])]
    groups += [(f"person {low}-{low + 31} px tall" if low < 224 else "person >= 224 px tall", scores)
               for low, scores in sorted(by_height.items())]
    groups += sorted(by_background.items())
    extra = " | ".join(f"{sum(sum(s >= t for s in row['others']) for row in rows) / len(rows):.3f}" for t in thresholds)
    text = (f"Labelled person found (IoU >= 0.5) in the full frame, {args.split} split of {args.data}:\n\n" +
            share_table(groups, thresholds) +
            "\n\nOther boxes per record (bystanders, passers-by and false alarms) at " +
            ", ".join(f"{t:g}" for t in thresholds) + f": {extra}\n")
    print(text)
    with open(os.path.join(args.out, "recall.md"), "w") as f:
        f.write(text)


def photos(args, thresholds):
    from training.synth.backgrounds import PHOTOS
    views_dir = os.path.join(args.out, "views")
    os.makedirs(views_dir, exist_ok=True)
    rng = random.Random(args.seed)
    paths = []
    for photo_id, path, *_, split in PHOTOS:
        photo = cv2.imread(path)
        if photo is None:
            raise SystemExit(f"detector_threshold_study: cannot read {path} (install the wallpaper packages: "
                             "URGR_DEPS_SYNTH=1 scripts/install_deps.sh)")
        height, width = photo.shape[:2]
        for k in range(args.views):
            w = int(width * rng.uniform(0.2, 1.0))
            h = int(w * 3 / 4)
            if h > height:
                h, w = height, int(height * 4 / 3)
            x, y = rng.randint(0, width - w), rng.randint(0, height - h)
            view = cv2.resize(photo[y:y + h, x:x + w], (640, 480), interpolation=cv2.INTER_AREA)
            out = os.path.join(views_dir, f"{photo_id.replace('/', '_')}__{split}__{k:02d}.jpg")
            cv2.imwrite(out, view, [cv2.IMWRITE_JPEG_QUALITY, 90])
            paths.append(out)
    result = subprocess.run([args.urgr_image, "--classifier", "", "--tiles", "9", "--score-threshold",
                             str(min(thresholds)), *paths], capture_output=True, text=True)
    if result.returncode != 0:
        raise SystemExit(f"detector_threshold_study: urgr_image failed: {result.stderr}")
    outputs = [json.loads(line) for line in result.stdout.splitlines()]
    with open(os.path.join(args.out, "photos.jsonl"), "w") as f:
        f.write(result.stdout)
    per_photo = collections.defaultdict(list)
    for o in outputs:
        per_photo[os.path.basename(o["image"]).split("__")[0]].append([p["score"] for p in o["persons"]])
    lines = ["| photo | views | " + " | ".join(f"boxes >= {t:g}" for t in thresholds) + " |",
             "|---|---|" + "---|" * len(thresholds)]
    everything = [s for views in per_photo.values() for s in views]
    for name, views in sorted(per_photo.items()) + [("all (per view)", everything)]:
        counts = [sum(sum(x >= t for x in v) for v in views) for t in thresholds]
        cells = [f"{c / len(views):.2f}" if name.startswith("all") else str(c) for c in counts]
        lines.append(f"| {name} | {len(views)} | " + " | ".join(cells) + " |")
    text = (f"False person boxes on {len(outputs)} views of real photos without people (urgr_image, full frame "
            f"+ 9 tiles):\n\n" + "\n".join(lines) + "\n")
    print(text)
    with open(os.path.join(args.out, "photos.md"), "w") as f:
        f.write(text)
    # The boxes at or above the highest threshold, to check by eye that nobody is in them.
    tiles = []
    for o in outputs:
        image = cv2.imread(o["image"])
        for p in o["persons"]:
            if p["score"] < max(thresholds):
                continue
            x, y, w, h = [int(round(v)) for v in p["box"]]
            m = int(max(w, h) * 0.3)
            tile = cv2.resize(image[max(0, y - m):y + h + m, max(0, x - m):x + w + m], (96, 128))
            cv2.putText(tile, f"{p['score']:.2f}", (2, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 255, 255), 1)
            tiles.append(tile)
    if tiles:
        tiles += [np.zeros_like(tiles[0])] * (-len(tiles) % 8)
        cv2.imwrite(os.path.join(args.out, "photo_false_boxes.png"),
                    np.vstack([np.hstack(tiles[i:i + 8]) for i in range(0, len(tiles), 8)]))


def still(args):
    photos_jsonl = os.path.join(args.out, "photos.jsonl")
    if not os.path.exists(photos_jsonl):
        raise SystemExit(f"detector_threshold_study: no {photos_jsonl}: run the photos mode into {args.out} first")
    with open(photos_jsonl) as f:
        views = [json.loads(line) for line in f]
    views = [v["image"] for v in views if any(p["score"] >= args.min_score for p in v["persons"])]
    out = os.path.join(args.out, "still")
    os.makedirs(os.path.join(out, "frames"), exist_ok=True)
    rng = np.random.default_rng(args.seed)
    gap_rng = np.random.default_rng(args.seed + 1)  # the views' noise is the same with or without gaps
    fx = 320.0 / np.tan(np.radians(65.0) / 2)  # urgr_eval's default camera, written out so nothing is assumed
    frame = 0
    with open(os.path.join(out, "labels.jsonl"), "w") as labels:
        def write(image, name, background, noise):
            nonlocal frame
            noisy = np.clip(image + noise.normal(0, args.noise, image.shape), 0, 255).astype(np.uint8)
            cv2.imwrite(os.path.join(out, name), noisy, [cv2.IMWRITE_JPEG_QUALITY, 85])
            labels.write(json.dumps({
                "image": name, "gesture": "none", "arm": None, "distance_m": None, "person_box": None,
                "frame": frame, "split": "test",
                "camera": {"width": 640, "height": 480, "fx": round(fx, 4), "fy": round(fx, 4), "cx": 320.0, "cy": 240.0},
                "background": background}) + "\n")
            frame += 1

        for clip, path in enumerate(views):
            view = cv2.imread(path).astype(np.float32)
            for k in range(args.clip_frames):
                write(view, f"frames/clip{clip:03d}_{k:02d}.jpg", "real photo without people: " + os.path.basename(path),
                      rng)
            # A cut to a blank view (the photo's mean colour) ends every identity before the next view:
            # without it a false box at the same place in two views is one tracked "person".
            blank = np.full_like(view, view.reshape(-1, 3).mean(axis=0))
            for k in range(args.gap_frames):
                write(blank, f"frames/clip{clip:03d}_gap{k:02d}.jpg", "blank view between photos", gap_rng)
    print(f"{len(views)} still clips of {args.clip_frames} frames (+ {args.gap_frames} blank) in {out}")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("mode", choices=("recall", "photos", "still"))
    parser.add_argument("--out", required=True, help="folder for the tables and raw results")
    parser.add_argument("--thresholds", default="0.35,0.3,0.25,0.2,0.15,0.1",
                        help="comma-separated detector thresholds; the lowest is the one run")
    parser.add_argument("--detector", default=os.path.join(ROOT, "models", "person_detector.onnx"))
    parser.add_argument("--data", help="recall: a generated dataset folder (labels.jsonl + images)")
    parser.add_argument("--split", default="test", help="recall: the split to read")
    parser.add_argument("--limit", type=int, default=0, help="recall: only the first N records (0 = all)")
    parser.add_argument("--threads", type=int, default=1, help="recall: OpenCV threads")
    parser.add_argument("--urgr-image", default=os.path.join(ROOT, "build-urgr", "devel", "lib", "urgr", "urgr_image"),
                        help="photos: the urgr_image binary")
    parser.add_argument("--views", type=int, default=24, help="photos: views per photo")
    parser.add_argument("--seed", type=int, default=17, help="photos: where the views are cut; still: the noise")
    parser.add_argument("--min-score", type=float, default=0.35, help="still: views with a false box at least this")
    parser.add_argument("--clip-frames", type=int, default=20, help="still: frames per view")
    parser.add_argument("--gap-frames", type=int, default=0,
                        help="still: blank frames after each view (more than the tracker's max_missed, 8, "
                             "make each view a new scene with new identities)")
    parser.add_argument("--noise", type=float, default=2.0, help="still: sensor noise, grey levels (std)")
    args = parser.parse_args()
    thresholds = sorted({float(t) for t in args.thresholds.split(",")}, reverse=True)
    if not thresholds or not all(0 < t <= 1 for t in thresholds):
        parser.error("--thresholds must be numbers in (0, 1]")
    os.makedirs(args.out, exist_ok=True)
    if args.mode == "recall":
        if not args.data:
            parser.error("recall needs --data")
        recall(args, thresholds)
    elif args.mode == "photos":
        photos(args, thresholds)
    else:
        still(args)


if __name__ == "__main__":
    main()
