#!/usr/bin/python3
"""A tiny generated dataset in the urgr format, for smoke tests: each gesture class is a coloured
shape of its own kind ("the person"), drawn at a size that shrinks with distance on a noisy
background. Some near records carry an `hr_image` (the scene drawn at twice the resolution, with
`hr_person_box`). Deterministic for a seed.

  /usr/bin/python3 training/tests/tiny_dataset.py OUT_DIR [--per-class 8] [--seed 0]
"""
import argparse
import json
import os

import cv2
import numpy as np

from training.urgr_train import GESTURES

FRAME_W, FRAME_H = 160, 120
COLOURS = [(40, 40, 220), (40, 200, 40), (220, 60, 40), (0, 200, 220), (200, 0, 200), (230, 230, 230)]


def draw_scene(gesture_index, centre, size, scale, rng_state):
    rng = np.random.default_rng(rng_state)
    frame = rng.integers(40, 110, (FRAME_H * scale, FRAME_W * scale, 3), dtype=np.uint8)
    frame = cv2.GaussianBlur(frame, (5, 5), 0)
    cx, cy = int(centre[0] * scale), int(centre[1] * scale)
    r = max(2, int(size * scale / 2))
    colour = COLOURS[gesture_index]
    shape = gesture_index
    if shape == 0:
        cv2.circle(frame, (cx, cy), r, colour, -1)
    elif shape == 1:
        cv2.rectangle(frame, (cx - r, cy - r), (cx + r, cy + r), colour, -1)
    elif shape == 2:
        pts = np.array([[cx, cy - r], [cx - r, cy + r], [cx + r, cy + r]], np.int32)
        cv2.fillPoly(frame, [pts], colour)
    elif shape == 3:
        t = max(1, r // 3)
        cv2.rectangle(frame, (cx - r, cy - t), (cx + r, cy + t), colour, -1)
        cv2.rectangle(frame, (cx - t, cy - r), (cx + t, cy + r), colour, -1)
    elif shape == 4:
        cv2.circle(frame, (cx, cy), r, colour, max(1, r // 3))
    else:
        cv2.rectangle(frame, (cx - r // 3, cy - r), (cx + r // 3, cy + r), colour, -1)
    return frame, [cx - r, cy - r, 2 * r, 2 * r]


def generate(out_dir, per_class=8, seed=0, hr_every=3):
    os.makedirs(out_dir, exist_ok=True)
    rng = np.random.default_rng(seed)
    lines = []
    for g, gesture in enumerate(GESTURES):
        for i in range(per_class):
            distance = float(rng.uniform(2.0, 28.0)) if i % 2 else float(rng.uniform(2.0, 8.0))
            size = float(np.clip(200.0 / distance, 8, 50))
            centre = (float(rng.uniform(size / 2 + 1, FRAME_W - size / 2 - 1)), float(rng.uniform(size / 2 + 1, FRAME_H - size / 2 - 1)))
            scene_seed = int(rng.integers(1 << 30))
            frame, box = draw_scene(g, centre, size, 1, scene_seed)
            name = f"{gesture}_{i:03d}.png"
            cv2.imwrite(os.path.join(out_dir, name), frame)
            split = "val" if i % 4 == 3 else "train"
            record = {"image": name, "gesture": gesture, "distance_m": round(distance, 2), "person_box": box,
                      "arm": "right" if i % 2 else "left", "seed": scene_seed, "background": "noise",
                      "split": split,
                      "camera": {"fx": 150.0, "fy": 150.0, "cx": FRAME_W / 2, "cy": FRAME_H / 2,
                                 "width": FRAME_W, "height": FRAME_H, "height_m": 1.0, "pitch_rad": 0.0}}
            if i % hr_every == 0:
                hr, hr_box = draw_scene(g, centre, size, 2, scene_seed)
                hr_name = f"{gesture}_{i:03d}_hr.png"
                cv2.imwrite(os.path.join(out_dir, hr_name), hr)
                record.update(hr_image=hr_name, hr_person_box=hr_box)
            lines.append(json.dumps(record))
    with open(os.path.join(out_dir, "labels.jsonl"), "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
    return len(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out_dir")
    parser.add_argument("--per-class", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(f"wrote {generate(args.out_dir, args.per_class, args.seed)} records to {args.out_dir}")


if __name__ == "__main__":
    main()
