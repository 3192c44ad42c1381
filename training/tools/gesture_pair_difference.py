#!/usr/bin/python3
"""How much of two gestures reaches the webcam: render the same scene (same seed: person, camera,
backdrop, light, sensor noise) once per gesture of a pair and count the frame pixels that differ,
per distance. For thumbs-up against thumbs-down (the generator poses them alike but for the thumb
and a little of the forearm's tilt) this bounds what any classifier can read from a 640x480 frame
at each distance; models/README.md quotes it.

  /usr/bin/python3 -m training.tools.gesture_pair_difference --pairs 40 --distances 3,8,13,18,23,27
  /usr/bin/python3 -m training.tools.gesture_pair_difference --gestures pointing,stop ...

A pixel "differs" when any channel changes by more than --threshold grey levels (the sensor's noise
and JPEG come after the figure from the same draws, so equal scenes give equal pixels)."""
import argparse
import json

import numpy as np

from training.synth import scene
from training.synth.body import GESTURES


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--gestures", default="thumbs_up,thumbs_down", help="the pair, comma-separated")
    parser.add_argument("--distances", default="3,8,13,18,23,27", help="metres, comma-separated")
    parser.add_argument("--pairs", type=int, default=40, help="scenes per distance")
    parser.add_argument("--threshold", type=int, default=10, help="grey levels")
    parser.add_argument("--split", default="test", help="the generator split whose backgrounds are used")
    parser.add_argument("--seed", type=int, default=900000, help="first scene seed")
    parser.add_argument("--out-json", help="also write the table here")
    args = parser.parse_args(argv)
    args.gestures = args.gestures.split(",")
    if len(args.gestures) != 2 or any(g not in GESTURES for g in args.gestures):
        parser.error(f"--gestures: two of {', '.join(GESTURES)}")
    args.distances = [float(d) for d in args.distances.split(",")]
    return args


def render(seed, split, gesture, distance):
    # No random edge cases (occluders, gloves, ...): the bound for a visible hand.
    opts = scene.Options(distance_min=distance, distance_max=distance, gesture=gesture, arm="right", hr_size=64,
                         edge_p={})
    return scene.render_sample(seed, split, opts)


def main(argv=None):
    args = parse_args(argv)
    rows = []
    for distance in args.distances:
        counts, box_heights, tried = [], [], 0
        seed = args.seed
        while len(counts) < args.pairs and tried < 4 * args.pairs:
            tried, seed = tried + 1, seed + 1
            try:
                a, b = (render(seed, args.split, g, distance) for g in args.gestures)
            except RuntimeError:  # the sampled person fell outside the frame: another scene
                continue
            diff = np.abs(a["image"].astype(np.int16) - b["image"].astype(np.int16)).max(2)
            counts.append(int((diff > args.threshold).sum()))
            box_heights.append(float(a["label"]["person_box"][3]))
        counts = np.array(counts)
        row = {"distance_m": distance, "pairs": int(len(counts)), "box_height_px_median": float(np.median(box_heights)),
               "differing_px_median": float(np.median(counts)), "differing_px_p10": float(np.percentile(counts, 10)),
               "differing_px_p90": float(np.percentile(counts, 90)), "no_difference_share": float((counts == 0).mean())}
        rows.append(row)
        print(f"{distance:5.1f} m: {row['pairs']} pairs, person {row['box_height_px_median']:.0f} px tall; pixels that "
              f"differ by > {args.threshold}: median {row['differing_px_median']:.0f} (p10 {row['differing_px_p10']:.0f}, "
              f"p90 {row['differing_px_p90']:.0f}); identical frames {100 * row['no_difference_share']:.0f}%", flush=True)
    if args.out_json:
        with open(args.out_json, "w", encoding="utf-8") as f:
            json.dump({"gestures": args.gestures, "threshold": args.threshold, "rows": rows}, f, indent=2)


if __name__ == "__main__":
    main()
