#!/usr/bin/python3
"""Rows = gestures, columns = random samples in a distance range, crops as the classifier sees them (no augmentation)."""
import sys, cv2, numpy as np
sys.path.insert(0, "/work/main/training")
from urgr_train import GESTURES
from urgr_train.dataset import GestureDataset
from urgr_train.preprocess import to_image
data, split, out, size, dmin, dmax = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6])
ncol = 8
ds = GestureDataset(data, split, size, augment=False, seed=0)
rng = np.random.default_rng(2)
rows = []
for g in GESTURES:
    idx = [i for i, r in enumerate(ds.records) if r["gesture"] == g and dmin <= r["distance_m"] < dmax]
    tiles = []
    for i in rng.choice(idx, ncol, replace=False):
        r = ds.records[int(i)]
        im = cv2.resize(to_image(ds[int(i)]["image"]), (144, 144), interpolation=cv2.INTER_NEAREST)
        t = f"{g[:8]} {r['arm'] or r.get('none_pose')} {r['distance_m']:.0f}"
        cv2.putText(im, t, (2, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (0, 0, 0), 3)
        cv2.putText(im, t, (2, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (255, 255, 255), 1)
        tiles.append(im)
    rows.append(np.hstack(tiles))
cv2.imwrite(out, np.vstack(rows)); print(out)
