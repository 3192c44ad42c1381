#!/usr/bin/python3
"""A clip of real people who make no gesture, as a urgr dataset folder, to measure how often the
gesture models (trained on synthetic renderings only) read a gesture into real footage.

The frames are opencv-doc's vtest.avi (real pedestrians in a plaza, 768x576, 795 frames; opencv-doc
sample data, Apache-2.0 AND BSD-3-Clause): nobody in it gestures at the camera, so every frame is
labelled NONE. Each frame is resized to 640x480 (the same 4:3) and, with --scale s < 1, shrunk by s and
centred on a 640x480 canvas of its mean colour (as scripts/detector_render.py --real-footage), so the
people stay real pixels, only smaller: the walkers are ~65-75 px tall at scale 1 (~12-13 m for a
1.75 m person at 65 deg HFOV) and half that at 0.5 (~25 m).

  /usr/bin/python3 scripts/make_real_none_clip.py --out DIR [--scale 1] [--every 1] [--max-frames N]
  urgr_eval --dataset DIR --sequence --hand-locator models/hand_locator.onnx \\
      --hand-classifier models/hand_classifier.onnx --behavior config/behavior.yaml --out REPORT

Every record is NONE, so urgr_eval's "NONE read as a gesture" and the behaviour replay's actions on
NONE are the numbers that matter; person boxes and distances are not labelled (null).
"""
import argparse
import json
import os
import sys

import cv2
import numpy as np

VTEST = "/usr/share/doc/opencv-doc/examples/data/vtest.avi"
WIDTH, HEIGHT = 640, 480
LICENCE = "Apache-2.0 AND BSD-3-Clause (opencv-doc sample data)"


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--video", default=VTEST, help="the source video (default: opencv-doc's vtest.avi)")
    parser.add_argument("--out", required=True, help="dataset folder to write (frames/ and labels.jsonl)")
    parser.add_argument("--scale", type=float, default=1.0, help="shrink factor in (0, 1] of the 640x480 frame")
    parser.add_argument("--every", type=int, default=1, help="keep every Nth frame of the video")
    parser.add_argument("--max-frames", type=int, default=0, help="stop after this many kept frames (0: all)")
    parser.add_argument("--hfov-deg", type=float, default=65.0, help="the camera model written to the labels")
    args = parser.parse_args(argv)
    if not 0 < args.scale <= 1:
        parser.error(f"--scale must be in (0, 1], got {args.scale}")
    if args.every < 1 or args.max_frames < 0:
        parser.error("--every must be >= 1 and --max-frames >= 0")
    return args


def place(frame, scale):
    """The 640x480 frame, or the frame shrunk by `scale` centred on a canvas of its mean colour."""
    frame = cv2.resize(frame, (WIDTH, HEIGHT), interpolation=cv2.INTER_AREA)
    if scale == 1.0:
        return frame
    w, h = max(1, round(WIDTH * scale)), max(1, round(HEIGHT * scale))
    small = cv2.resize(frame, (w, h), interpolation=cv2.INTER_AREA)
    canvas = np.empty_like(frame)
    canvas[:] = frame.reshape(-1, 3).mean(0).round().astype(np.uint8)
    x0, y0 = (WIDTH - w) // 2, (HEIGHT - h) // 2
    canvas[y0:y0 + h, x0:x0 + w] = small
    return canvas


def main(argv=None):
    args = parse_args(argv)
    video = cv2.VideoCapture(args.video)
    if not video.isOpened():
        print(f"make_real_none_clip: cannot read {args.video} (opencv-doc installs vtest.avi)", file=sys.stderr)
        return 1
    os.makedirs(os.path.join(args.out, "frames"), exist_ok=True)
    fx = (WIDTH / 2) / np.tan(np.radians(args.hfov_deg) / 2)
    camera = {"width": WIDTH, "height": HEIGHT, "fx": round(float(fx), 4), "fy": round(float(fx), 4),
              "cx": WIDTH / 2, "cy": HEIGHT / 2}
    kept, index = 0, 0
    with open(os.path.join(args.out, "labels.jsonl"), "w", encoding="utf-8") as labels:
        while True:
            ok, frame = video.read()
            if not ok:
                break
            if index % args.every == 0:
                name = f"frames/frame_{kept:05d}.jpg"
                if not cv2.imwrite(os.path.join(args.out, name), place(frame, args.scale),
                                   [cv2.IMWRITE_JPEG_QUALITY, 95]):
                    print(f"make_real_none_clip: cannot write {os.path.join(args.out, name)}", file=sys.stderr)
                    return 1
                record = {"image": name, "gesture": "none", "arm": None, "distance_m": None, "person_box": None,
                          "frame": kept, "camera": camera, "split": "test",
                          "background": f"real footage: {os.path.basename(args.video)} frame {index}, scale {args.scale}",
                          "background_licence": LICENCE}
                labels.write(json.dumps(record) + "\n")
                kept += 1
                if args.max_frames and kept >= args.max_frames:
                    break
            index += 1
    if kept == 0:
        print(f"make_real_none_clip: {args.video} gave no frames", file=sys.stderr)
        return 1
    print(f"make_real_none_clip: {kept} frames (scale {args.scale}) in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
