#!/usr/bin/python3
"""How small a real person the shipped person detector still finds: the people of
test/fixtures/pose/people.json (real photos from Debian packages, boxes by the detector or by hand)
shrunk so each is H px tall (the whole image resized with INTER_AREA), pasted with the person's box
centred on a 640x480 frame of the image's mean colour, and searched as urgr_image searches a still
frame (the full frame and the 3x3 zoomed tiles). A person counts as found when a reported person box
overlaps the shrunk labelled box with IoU >= 0.3 (urgr_hand_placement's rule).

The frame around the shrunk photo is flat, so this is the detector on real people without the clutter
of a whole scene: the yardstick the renders' "fully visible" recall (synth/realism.py) is held to.

  python3 -m training.tools.detector_drift --urgr-image BUILD/devel/lib/urgr/urgr_image
                                           [--heights 120 80 60 45] [--models models] [--markdown]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np

REPO = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from scripts import validate_tfjs as runtime  # (the people fixture and its images)
from training.urgr_train.crop import box_iou
from training.urgr_train.tables import print_table

WIDTH, HEIGHT = 640, 480
MATCH_IOU = 0.3


def shrunk_frame(image, box, height):
    """(640x480 frame, the box in it): `image` resized so `box` is `height` px tall, the box's centre
    at the frame's centre, the rest of the frame the image's mean colour."""
    factor = height / box[3]
    small = cv2.resize(image, (max(1, round(image.shape[1] * factor)), max(1, round(image.shape[0] * factor))),
                       interpolation=cv2.INTER_AREA if factor < 1 else cv2.INTER_CUBIC)
    fx, fy = small.shape[1] / image.shape[1], small.shape[0] / image.shape[0]
    frame = np.empty((HEIGHT, WIDTH, 3), np.uint8)
    frame[:] = image.reshape(-1, 3).mean(axis=0).round().astype(np.uint8)
    ox = int(round(WIDTH / 2 - (box[0] + box[2] / 2) * fx))
    oy = int(round(HEIGHT / 2 - (box[1] + box[3] / 2) * fy))
    x0, y0 = max(0, ox), max(0, oy)
    x1, y1 = min(WIDTH, ox + small.shape[1]), min(HEIGHT, oy + small.shape[0])
    if x1 > x0 and y1 > y0:
        frame[y0:y1, x0:x1] = small[y0 - oy:y1 - oy, x0 - ox:x1 - ox]
    return frame, [box[0] * fx + ox, box[1] * fy + oy, box[2] * fx, box[3] * fy]


def found(persons, box):
    """Whether any reported person box matches the labelled box."""
    return any(box_iou(p["box"], box) >= MATCH_IOU for p in persons)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--urgr-image", required=True, help="the urgr_image binary (the build's devel/lib/urgr/)")
    parser.add_argument("--models", default=os.path.join(REPO, "models"))
    parser.add_argument("--heights", type=int, nargs="+", default=[120, 80, 60, 45])
    parser.add_argument("--markdown", action="store_true")
    args = parser.parse_args(argv)
    if not os.access(args.urgr_image, os.X_OK):
        parser.error(f"--urgr-image {args.urgr_image} is not an executable")
    if any(h < 8 for h in args.heights):
        parser.error("--heights must be >= 8 px")

    people = runtime.load_people()
    rows = []
    with tempfile.TemporaryDirectory() as work:
        jobs = []
        for person in people["people"]:
            image = runtime.read_frame(people["images"][person["image"]], person.get("frame"))
            for height in args.heights:
                frame, box = shrunk_frame(image, person["box"], height)
                path = os.path.join(work, f"{person['id']}_{height}.png")
                cv2.imwrite(path, frame)
                jobs.append((path, person["id"], height, box))
        run = subprocess.run([args.urgr_image, "--models", args.models, "--tiles", "9"] + [j[0] for j in jobs],
                             capture_output=True, text=True)
        if run.returncode != 0:
            sys.exit(f"detector_drift: urgr_image failed ({run.returncode}): {run.stderr.strip()[-400:]}")
        answers = {}
        for line in run.stdout.splitlines():
            answer = json.loads(line)
            answers[answer["image"]] = answer.get("persons") or []
    for height in args.heights:
        hits = [(pid, found(answers[path], box)) for path, pid, h, box in jobs if h == height]
        missed = [pid for pid, hit in hits if not hit]
        rows.append([str(height), f"{sum(hit for _, hit in hits)} of {len(hits)}", ", ".join(missed) or "-"])
    print_table(["person height (px)", "found", "missed"], rows, args.markdown)
    return 0


if __name__ == "__main__":
    sys.exit(main())
