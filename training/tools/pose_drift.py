#!/usr/bin/python3
"""How far the pose estimator sees: the real people of test/fixtures/pose/people.json shrunk to a
given height in pixels (the whole image resized with INTER_AREA, the box with it), then cropped by
the runtime's rule (square of max(w, h) * crop scale, bicubic upscale to the net input) and decoded
as the C++ runtime does (scripts/validate_tfjs.py holds the Python copy of both).

Two numbers per height, each over person height:
  drift  - the wrists' distance from the same net's answer on the full-resolution image (all people);
  error  - the wrists' distance from the hand-marked wrists (the people with marks).
Printed as the median over wrists, the share under 0.05 and the worst.

--hqnet CKPT adds a row per height with HQ-Net in front of the pose: the person's crop (the crop rule,
diag / a margin) restored at HQ-Net's input size as the runtime restores it, then the image upscaled
(bicubic) by the factor that gives the crop region HQ-Net's size, with the restored crop pasted over
its region; the pose's square crop is then taken from that image.

  python3 -m training.tools.pose_drift [--model models/pose_estimator.onnx] [--heights 100 60 40 30]
                                       [--crop-scales 1.25] [--hqnet RUN/best.pt] [--markdown]
"""
import argparse
import os
import sys

import cv2
import numpy as np

REPO = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from scripts import validate_tfjs as runtime  # (the crop rule and the decode, as in the C++)
from training.urgr_train import sr
from training.urgr_train.pose_cache import PoseNet

WRISTS = ("left_wrist", "right_wrist")


def wrists(pose, image, box, scale):
    """The two wrists in image pixels (pixel-centre coordinates, as the C++ reports them) and their scores."""
    found = pose(image, box, scale)
    if found is None:
        return None
    return {name: (found[name][0] - 0.5, found[name][1] - 0.5, found[name][2]) for name in WRISTS}


def mark_errors(person, points):
    """Distances of the hand-marked wrists from `points` (name -> (x, y)), over person height. Where
    the fixture says the sides are uncertain, the marks may match either wrist: the assignment with
    the smaller worst distance counts."""
    marks = person["wrists"]
    if not marks:
        return []

    def distances(assign):
        return [float(np.hypot(points[assign[name]][0] - m[0], points[assign[name]][1] - m[1])) / person["height"]
                for name, m in marks.items()]

    straight = distances({name: name for name in WRISTS})
    if person.get("sides_certain", True):
        return straight
    swapped = distances({"left_wrist": "right_wrist", "right_wrist": "left_wrist"})
    return straight if max(straight) <= max(swapped) else swapped


def summary(values):
    if not values:
        return "-"
    values = np.array(values)
    return f"{np.median(values):.3f} ({np.mean(values < 0.05):.2f}, max {values.max():.3f})"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", default=os.path.join(REPO, "models", "pose_estimator.onnx"))
    parser.add_argument("--heights", type=int, nargs="+", default=[100, 60, 40, 30])
    parser.add_argument("--crop-scales", type=float, nargs="+", help="default: the sidecar's crop.scale")
    parser.add_argument("--hqnet", help="an HQ-Net checkpoint (train_hqnet.py): also the rows with it in front")
    parser.add_argument("--markdown", action="store_true")
    args = parser.parse_args()

    pose = PoseNet(args.model)
    people = runtime.load_people()
    frames = {p["id"]: runtime.read_frame(people["images"][p["image"]], p.get("frame")) for p in people["people"]}
    scales = args.crop_scales or [pose.sidecar["crop"]["scale"]]
    hqnet = sr.load_hqnet_view(args.hqnet) if args.hqnet else None
    header = ["crop scale", "upscaling", "person height (px)", "wrist drift from full resolution", "wrist error against the marks",
              "wrist score (median)"]
    print("| " + " | ".join(header) + " |" if args.markdown else "\t".join(header))
    if args.markdown:
        print("|" + "---|" * len(header))
    for scale in scales:
        full = {p["id"]: wrists(pose, frames[p["id"]], p["box"], scale) for p in people["people"]}
        rows = [(h, "bicubic") for h in ["full"] + args.heights]
        if hqnet is not None:
            rows += [(h, "HQ-Net") for h in args.heights]
        for height, upscaling in rows:
            drift, error, scores = [], [], []
            for person in people["people"]:
                image, box = frames[person["id"]], person["box"]
                factor = 1.0 if height == "full" else height / person["height"]
                if factor != 1.0:
                    size = (max(1, round(image.shape[1] * factor)), max(1, round(image.shape[0] * factor)))
                    fx, fy = size[0] / image.shape[1], size[1] / image.shape[0]
                    image = cv2.resize(image, size, interpolation=cv2.INTER_AREA if factor < 1 else cv2.INTER_CUBIC)
                    box = [box[0] * fx, box[1] * fy, box[2] * fx, box[3] * fy]
                else:
                    fx = fy = 1.0
                if upscaling == "HQ-Net":
                    image, box, view = sr.hqnet_view(hqnet, image, box)
                    fx, fy = fx * view, fy * view
                found = wrists(pose, image, box, scale)
                if found is None:
                    continue
                points = {}
                for name in WRISTS:
                    # Back to full-resolution pixels (pixel-centre coordinates scale about -0.5).
                    points[name] = ((found[name][0] + 0.5) / fx - 0.5, (found[name][1] + 0.5) / fy - 0.5)
                    scores.append(found[name][2])
                    reference = full[person["id"]][name]
                    drift.append(np.hypot(points[name][0] - reference[0], points[name][1] - reference[1]) /
                                 person["height"])
                error.extend(mark_errors(person, points))
            row = [f"{scale:g}", upscaling, str(height), summary(drift) if height != "full" else "0", summary(error),
                   f"{np.median(scores):.2f}"]
            print("| " + " | ".join(row) + " |" if args.markdown else "\t".join(row))
    return 0


if __name__ == "__main__":
    sys.exit(main())
