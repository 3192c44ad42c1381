#!/usr/bin/python3
"""Contact sheet of generated samples for judging them by eye: one row per gesture, one column per
distance; each tile is the crop-rule crop of the webcam frame (what the classifier sees), upscaled with
nearest-neighbour so far samples show their real pixel count, with the zoomed pair beside it.

  /usr/bin/python3 -m training.synth.contact_sheet --out sheet.png [--distances 5 10 15 22] [--seed 1]
"""
import argparse

import cv2
import numpy as np

from training.synth import scene
from training.synth.body import GESTURES
from training.synth.generate import sample_seed

TILE = 160


def tile_for(sample):
    L = sample["label"]
    x, y, w, h = (int(round(v)) for v in L["hr_crop"])
    crop = sample["image"][y:y + max(h, 1), x:x + max(w, 1)]
    lo = cv2.resize(crop, (TILE, TILE), interpolation=cv2.INTER_NEAREST)
    hi = cv2.resize(sample["hr_image"], (TILE, TILE), interpolation=cv2.INTER_AREA)
    t = np.hstack([lo, hi])[..., ::-1].copy()
    text = "%s %.1fm %s h=%dpx" % (L["arm"] or L["none_pose"], L["distance_m"], L["background"].split("/")[-1][:10],
                                   L["person_box"][3])
    cv2.putText(t, text, (3, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.36, (0, 0, 0), 3)
    cv2.putText(t, text, (3, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.36, (255, 255, 255), 1)
    return t


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True)
    p.add_argument("--distances", type=float, nargs="+", default=[5, 10, 15, 22])
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--split", default="train")
    p.add_argument("--edge-case", action="append", default=[])
    a = p.parse_args(argv)
    rows = []
    for gi, g in enumerate(GESTURES):
        tiles = []
        for di, d in enumerate(a.distances):
            opts = scene.Options(d, d + 0.5, 256, edge_p={}, force_edge=tuple(a.edge_case), gesture=g)
            s = scene.render_sample(sample_seed(a.seed, a.split, gi * 100 + di), a.split, opts)
            tiles.append(tile_for(s))
        row = np.hstack(tiles)
        label = np.zeros((row.shape[0], 90, 3), dtype=np.uint8)
        cv2.putText(label, g, (3, TILE // 2), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (255, 255, 255), 1)
        rows.append(np.hstack([label, row]))
    cv2.imwrite(a.out, np.vstack(rows))
    print(a.out)


if __name__ == "__main__":
    main()
