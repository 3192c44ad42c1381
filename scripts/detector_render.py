#!/usr/bin/python3
"""Renders 640x480 frames with one real person at a known distance, for the detector's recall tests.

The people are real: cut-outs of the pedestrians of opencv-doc's vtest.avi (hand-labelled boxes in
frames 0 and 300, masks by difference from the video's temporal median background). Each is scaled
to the pinhole height of a 1.6-1.9 m person at the chosen distance (65 deg horizontal FOV, camera
0.5 m above the ground, feet on the ground where the frame allows) and pasted onto a people-free
background: the vtest median background or opencv-doc street photos, with mild sensor noise.
This is not the synthetic-data generator of training/synth (gesturing mannequins); it exists so that
the detector is measured on real human appearance at every distance.

With --real-footage it writes instead the hand-labelled vtest frames themselves, resized to 640x480
and shrunk by each --scales factor (the shrunk frame centred on a 640x480 canvas of its mean colour, so
the people stay real pixels, only smaller), one labels.jsonl line per labelled person; distance_m is then the pinhole
distance of a 1.75 m person of that box height.

Writes DEST/labels.jsonl in the project's dataset format (person_box, distance_m, camera, ...).
  scripts/detector_render.py --images build/test_images --out DEST [--distances 2-28] [--per-distance 10]
  scripts/detector_render.py --images build/test_images --out DEST --real-footage [--scales 1,0.5,0.35]
"""
import argparse
import json
import math
import os
import sys

import cv2
import numpy as np

WIDTH, HEIGHT, HFOV_DEG, CAMERA_HEIGHT_M = 640, 480, 65.0, 0.5
# Hand-labelled pedestrians (x, y, w, h) in vtest.avi (the same labels as test/test_person_detector.cpp).
VTEST_PEOPLE = {
    0: [(254, 220, 29, 87), (501, 157, 28, 75), (640, 240, 44, 80)],
    300: [(187, 160, 32, 75), (244, 160, 26, 62), (298, 159, 24, 72), (312, 211, 32, 85), (582, 160, 31, 74),
          (620, 161, 22, 71)],
}
# People that overlap another labelled person (their cut-out would carry a piece of the other).
OVERLAPPING = {(300, 3), (300, 2)}


def read_video(path):
    video = cv2.VideoCapture(path)
    frames = []
    while True:
        ok, frame = video.read()
        if not ok:
            break
        frames.append(frame)
    if not frames:
        raise SystemExit(f"detector_render: cannot read frames from {path}")
    return frames


def cutouts(frames):
    """(patch BGR, alpha 0..1) per usable labelled pedestrian, tight to the mask."""
    background = np.median(np.stack(frames[::8]), axis=0).astype(np.uint8)
    out = []
    for index, boxes in VTEST_PEOPLE.items():
        frame = frames[index]
        for k, (x, y, w, h) in enumerate(boxes):
            if (index, k) in OVERLAPPING:
                continue
            x0, y0, x1, y1 = max(x - 3, 0), max(y - 3, 0), min(x + w + 3, frame.shape[1]), min(y + h + 3, frame.shape[0])
            diff = np.abs(frame[y0:y1, x0:x1].astype(np.int16) - background[y0:y1, x0:x1].astype(np.int16)).max(axis=2)
            mask = (diff > 28).astype(np.uint8)
            mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((5, 3), np.uint8))
            count, labels, stats, _ = cv2.connectedComponentsWithStats(mask)
            if count < 2:
                continue
            biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
            mask = (labels == biggest).astype(np.uint8)
            ys, xs = np.nonzero(mask)
            if ys.max() - ys.min() < 0.8 * h:
                continue  # the difference mask lost part of the body (clothes like the ground)
            ty0, ty1, tx0, tx1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
            patch = frame[y0:y1, x0:x1][ty0:ty1, tx0:tx1]
            alpha = cv2.GaussianBlur(mask[ty0:ty1, tx0:tx1].astype(np.float32), (3, 3), 0.7)
            out.append((patch, alpha, f"vtest{index}_{k}"))
    return background, out


def backgrounds(images_dir, vtest_background):
    found = [("vtest_median", vtest_background)]
    for name in ("leuvenA.jpg", "building.jpg"):
        image = cv2.imread(os.path.join(images_dir, name))
        if image is None:
            raise SystemExit(f"detector_render: cannot read {os.path.join(images_dir, name)}")
        found.append((name, image))
    return found


def render(rng, distance, cutout, background):
    patch, alpha, _ = cutout
    name, image = background
    # A random 80-100 % crop of the backdrop, stretched to the frame.
    scale = rng.uniform(0.8, 1.0)
    ch, cw = int(image.shape[0] * scale), int(image.shape[1] * scale)
    y, x = rng.integers(0, image.shape[0] - ch + 1), rng.integers(0, image.shape[1] - cw + 1)
    frame = cv2.resize(image[y:y + ch, x:x + cw], (WIDTH, HEIGHT), interpolation=cv2.INTER_AREA).astype(np.float32)

    fx = focal_px()
    height_m = rng.uniform(1.6, 1.9)
    h = fx * height_m / distance
    w = h * patch.shape[1] / patch.shape[0]
    hi, wi = max(int(round(h)), 4), max(int(round(w)), 2)
    interp = cv2.INTER_AREA if hi < patch.shape[0] else cv2.INTER_LINEAR
    person = cv2.resize(patch, (wi, hi), interpolation=interp).astype(np.float32)
    a = cv2.resize(alpha, (wi, hi), interpolation=interp)[..., None]
    horizon = HEIGHT / 2 + rng.uniform(-30, 30)
    feet = horizon + fx * CAMERA_HEIGHT_M / distance
    top = int(round(min(max(feet - hi, 0), HEIGHT - hi)))
    left = int(rng.integers(4, max(WIDTH - wi - 4, 5)))
    region = frame[top:top + hi, left:left + wi]
    region[:] = a * person + (1 - a) * region
    frame += rng.normal(0, 2.0, frame.shape)
    frame = np.clip(frame, 0, 255).astype(np.uint8)
    box = [float(left), float(top), float(wi), float(hi)]
    camera = {"fx": fx, "fy": fx, "cx": WIDTH / 2, "cy": HEIGHT / 2, "width": WIDTH, "height": HEIGHT,
              "height_m": CAMERA_HEIGHT_M, "pitch_rad": 0.0}
    return frame, box, camera, height_m, name


def focal_px():
    return (WIDTH / 2) / math.tan(math.radians(HFOV_DEG / 2))


def real_footage(frames, out, scales):
    """The labelled vtest frames at 640x480 and shrunk copies; returns the number of labelled people."""
    lines = 0
    with open(os.path.join(out, "labels.jsonl"), "w") as labels:
        for index, boxes in VTEST_PEOPLE.items():
            frame = frames[index]
            sx, sy = WIDTH / frame.shape[1], HEIGHT / frame.shape[0]
            base = cv2.resize(frame, (WIDTH, HEIGHT), interpolation=cv2.INTER_AREA)
            for scale in scales:
                w, h = int(round(WIDTH * scale)), int(round(HEIGHT * scale))
                small = cv2.resize(base, (w, h), interpolation=cv2.INTER_AREA) if scale < 1 else base
                left, top = (WIDTH - w) // 2, (HEIGHT - h) // 2
                fill = [float(v) for v in small.reshape(-1, 3).mean(axis=0)]
                image = cv2.copyMakeBorder(small, top, HEIGHT - h - top, left, WIDTH - w - left, cv2.BORDER_CONSTANT,
                                           value=fill)
                name = f"vtest{index:03d}_x{scale:.2f}.png"
                cv2.imwrite(os.path.join(out, name), image)
                kx, ky = sx * w / WIDTH, sy * h / HEIGHT
                for (x, y, bw, bh) in boxes:
                    box = [left + x * kx, top + y * ky, bw * kx, bh * ky]
                    labels.write(json.dumps({
                        "image": name, "gesture": "none", "distance_m": round(focal_px() * 1.75 / box[3], 2),
                        "person_box": [round(v, 2) for v in box], "arm": None, "background": "vtest.avi",
                        "split": "test", "vtest_frame": index, "scale": scale}) + "\n")
                    lines += 1
    return lines


def parse_distances(text):
    if "-" in text:
        low, high = (int(v) for v in text.split("-"))
        return list(range(low, high + 1))
    return [float(v) for v in text.split(",")]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--images", required=True, help="folder from test/tools/fetch_test_images.sh")
    parser.add_argument("--out", required=True)
    parser.add_argument("--distances", default="2-28", help="'2-28' (1 m bins, jittered +-0.5 m) or '20,25'")
    parser.add_argument("--per-distance", type=int, default=10)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--real-footage", action="store_true")
    parser.add_argument("--scales", default="1,0.5,0.35")
    args = parser.parse_args()

    frames = read_video(os.path.join(args.images, "vtest.avi"))
    if args.real_footage:
        os.makedirs(args.out, exist_ok=True)
        count = real_footage(frames, args.out, [float(v) for v in args.scales.split(",")])
        print(f"detector_render: {count} labelled real people in {args.out}")
        return 0
    vtest_background, people = cutouts(frames)
    if len(people) < 4:
        raise SystemExit(f"detector_render: only {len(people)} usable cut-outs from vtest.avi")
    scenes = backgrounds(args.images, vtest_background)
    binned = "-" in args.distances
    os.makedirs(args.out, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    with open(os.path.join(args.out, "labels.jsonl"), "w") as labels:
        for distance in parse_distances(args.distances):
            for k in range(args.per_distance):
                d = float(distance) + (rng.uniform(-0.5, 0.5) if binned else 0.0)
                d = max(d, 1.8)
                cutout = people[(k + int(distance)) % len(people)]
                frame, box, camera, height_m, background = render(rng, d, cutout, scenes[k % len(scenes)])
                name = f"d{distance:05.1f}_{k:02d}.png"
                cv2.imwrite(os.path.join(args.out, name), frame)
                labels.write(json.dumps({
                    "image": name, "gesture": "none", "distance_m": round(d, 3), "person_box": box, "arm": None,
                    "camera": camera, "seed": args.seed, "background": background, "split": "test",
                    "person_height_m": round(height_m, 3), "cutout": cutout[2], "bin_m": distance}) + "\n")
    print(f"detector_render: {len(parse_distances(args.distances)) * args.per_distance} frames in {args.out} "
          f"({len(people)} real cut-outs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
