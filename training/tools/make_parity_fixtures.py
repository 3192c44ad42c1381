#!/usr/bin/python3
"""Fixtures for the C++ side's parity with the Python preprocessing (no model involved):
- degradation_input.png -> degradation_q<Q>.png: the paper's degradation (urgr_train.degradation),
  which C++ reproduces bit-exactly with the same OpenCV calls;
- crop_cases.json: person boxes, frame sizes and `a` with the crop rectangle the rule gives.

  /usr/bin/python3 -m training.tools.make_parity_fixtures [--out test/fixtures/nets]
"""
import argparse
import json
import os

import cv2

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
from training.urgr_train.crop import crop_rect
from training.urgr_train.degradation import degrade, description
from training.urgr_train.export import parity_crop

QUALITIES = (10, 40)
CROP_CASES = [  # box [x, y, w, h], frame [w, h], a
    ([100, 100, 30, 40], [640, 480], 5.0),
    ([100.5, 100.25, 30.5, 40.75], [640, 480], 6.5),
    ([0, 0, 30, 40], [640, 480], 6.5),
    ([620, 450, 30, 40], [640, 480], 6.5),
    ([-50, -50, 800, 600], [640, 480], 6.5),
    ([300, 200, 12, 35], [640, 480], 6.5),
    ([311.75, 52.25, 61.875, 170.5], [640, 480], 3.0),  # float32-exact: C++ boxes are Rect2f
]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=os.path.join(REPO, "test", "fixtures", "nets"))
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    image = parity_crop(64, seed=11)
    cv2.imwrite(os.path.join(args.out, "degradation_input.png"), image)
    outputs = {}
    for quality in QUALITIES:
        name = f"degradation_q{quality}.png"
        cv2.imwrite(os.path.join(args.out, name), degrade(image, quality))
        outputs[str(quality)] = name
    with open(os.path.join(args.out, "degradation.json"), "w", encoding="utf-8") as f:
        json.dump({"format": "urgr-degradation-fixture", "input_png": "degradation_input.png",
                   "outputs_by_jpeg_quality": outputs, "steps": description(),
                   "expect": "bit-exact (same OpenCV calls and libjpeg)"}, f, indent=2)
        f.write("\n")
    cases = [{"person_box": box, "frame": frame, "a": a, "crop_rect": list(crop_rect(box, frame[0], frame[1], a))}
             for box, frame, a in CROP_CASES]
    with open(os.path.join(args.out, "crop_cases.json"), "w", encoding="utf-8") as f:
        json.dump({"format": "urgr-crop-fixture", "rule": "margin = sqrt(w^2 + h^2) / a on every side; "
                   "floor the origin, ceil the far edge, clamp to the frame", "cases": cases}, f, indent=2)
        f.write("\n")
    print(f"wrote degradation and crop fixtures to {args.out}")


if __name__ == "__main__":
    main()
