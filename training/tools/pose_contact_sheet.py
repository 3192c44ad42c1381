#!/usr/bin/python3
"""A contact sheet of the pose estimator on the real people of test/fixtures/pose/people.json (photos
that Debian ships: opencv-doc's messi5, basketball1/2 and vtest.avi, python3-skimage's astronaut;
licences in the fixture): each person's crop with the 17 keypoints and limbs drawn (keypoints scoring
>= 0.3), the hand-marked wrists as white rings, and below it the same person shrunk to 60 and 40 px
tall (bicubic upscaling to the net, as at run time).

  training/tools/pose_contact_sheet.py [--model models/pose_estimator.onnx] [--out docs/pose_contact_sheet.jpg]
"""
import argparse
import json
import os

import cv2
import numpy as np

REPO = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from scripts import validate_tfjs as runtime  # (the crop rule and the decode, as in the C++)

LIMBS = [("left_shoulder", "right_shoulder"), ("left_hip", "right_hip"), ("left_shoulder", "left_hip"),
         ("right_shoulder", "right_hip"), ("left_shoulder", "left_elbow"), ("left_elbow", "left_wrist"),
         ("right_shoulder", "right_elbow"), ("right_elbow", "right_wrist"), ("left_hip", "left_knee"),
         ("left_knee", "left_ankle"), ("right_hip", "right_knee"), ("right_knee", "right_ankle")]
TILE = 160
MIN_SCORE = 0.3


def keypoints(net, sidecar, image, box):
    """{name: (x, y, score)} in image pixels, or None for a box the crop rule refuses."""
    rect = runtime.square_crop_rect(box, (image.shape[1], image.shape[0]), sidecar["crop"]["scale"])
    if rect is None:
        return None, None
    net.setInput(runtime.movenet_blob(runtime.net_input(image, rect, sidecar["input"]["width"])))
    names = sidecar["output"]["names"]
    decoded = runtime.movenet_decode(dict(zip(names, net.forward(names))), sidecar["output"])
    left, top, side = rect
    return {name: (left + x * side - 0.5, top + y * side - 0.5, float(s))
            for name, (y, x, s) in zip(sidecar["keypoints"], decoded)}, rect


def tile(image, rect, points, marks, label):
    """The crop `rect` of `image` at TILE x TILE with the skeleton drawn."""
    left, top, side = rect
    scale = TILE / side
    canvas = np.zeros((TILE, TILE, 3), np.uint8)
    x0, y0 = max(0, int(left)), max(0, int(top))
    x1, y1 = min(image.shape[1], int(left + side)), min(image.shape[0], int(top + side))
    if x1 > x0 and y1 > y0:
        part = cv2.resize(image[y0:y1, x0:x1], (max(1, round((x1 - x0) * scale)), max(1, round((y1 - y0) * scale))),
                          interpolation=cv2.INTER_AREA)
        ox, oy = round((x0 - left) * scale), round((y0 - top) * scale)
        h, w = min(part.shape[0], TILE - oy), min(part.shape[1], TILE - ox)
        canvas[oy:oy + h, ox:ox + w] = part[:h, :w]
    at = lambda p: (int(round((p[0] - left) * scale)), int(round((p[1] - top) * scale)))  # noqa: E731
    for a, b in LIMBS:
        if points[a][2] >= MIN_SCORE and points[b][2] >= MIN_SCORE:
            cv2.line(canvas, at(points[a]), at(points[b]), (0, 200, 255), 1, cv2.LINE_AA)
    for p in points.values():
        if p[2] >= MIN_SCORE:
            cv2.circle(canvas, at(p), 2, (0, 200, 255), -1, cv2.LINE_AA)
    for mark in marks:
        cv2.circle(canvas, at(mark), 5, (255, 255, 255), 1, cv2.LINE_AA)
    cv2.putText(canvas, label, (3, TILE - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (255, 255, 255), 1, cv2.LINE_AA)
    return canvas


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model", default=os.path.join(REPO, "models", "pose_estimator.onnx"))
    parser.add_argument("--out", default=os.path.join(REPO, "docs", "pose_contact_sheet.jpg"))
    parser.add_argument("--heights", type=int, nargs="*", default=[60, 40], help="shrunk person heights, px")
    args = parser.parse_args()
    with open(os.path.splitext(args.model)[0] + ".json") as f:
        sidecar = json.load(f)
    net = cv2.dnn.readNetFromONNX(args.model)
    people = runtime.load_people()
    columns = []
    for person in people["people"]:
        image = runtime.read_frame(people["images"][person["image"]], person.get("frame"))
        box = person["box"]
        points, rect = keypoints(net, sidecar, image, box)
        if points is None:
            continue
        marks = list(person.get("wrists", {}).values())
        column = [tile(image, rect, points, marks, person["id"][:22])]
        for height in args.heights:
            f = height / box[3]
            small = cv2.resize(image, None, fx=f, fy=f, interpolation=cv2.INTER_AREA)
            sbox = [v * f for v in box]
            spoints, srect = keypoints(net, sidecar, small, sbox)
            if spoints is None:
                column.append(np.zeros((TILE, TILE, 3), np.uint8))
                continue
            column.append(tile(small, srect, spoints, [(m[0] * f, m[1] * f) for m in marks], "%d px" % height))
        columns.append(np.vstack(column))
    per_row = 8
    rows = []
    for i in range(0, len(columns), per_row):
        row = columns[i:i + per_row]
        row += [np.zeros_like(columns[0])] * (per_row - len(row))
        rows.append(np.hstack(row))
    sheet = np.vstack(rows)
    cv2.imwrite(args.out, sheet, [cv2.IMWRITE_JPEG_QUALITY, 85])
    print("pose_contact_sheet: %d people, %dx%d, written to %s" % (len(columns), sheet.shape[1], sheet.shape[0],
                                                                    os.path.relpath(args.out, REPO)))


if __name__ == "__main__":
    main()
