#!/usr/bin/python3
"""Diagnostic: the gesturing hand's box for records of a labels file, recovered from the generator
(the same seed gives the same figure; the render is skipped by stopping at the target figure) and
projected with the record's camera. Writes a labels file whose person_box is a square around that hand
(side 2.2 x the hand's extent, at least 8 px), images symlinked: a hand-centred crop of the SAME
webcam frames. Usage: hand_boxes.py IN_FOLDER OUT_FOLDER"""
import json, os, sys
import numpy as np
sys.path.insert(0, "/work/main/training")
from synth import scene, body as B
from synth.camera import Camera
src, dst = sys.argv[1], sys.argv[2]
gen = json.load(open("/work/data/synth/generator.json"))
opts = {}
for key, v in gen.items():
    split = key.split("/")[0]; o = v["options"]
    opts[split] = scene.Options(o["distance_min"], o["distance_max"], o["hr_size"], o["edge_p"], tuple(o["force_edge"]),
                                o["gesture"], o["arm"], o["photo_fraction"])
class Got(Exception):
    pass
orig = scene._person_figure
def capture(*a, **k):
    raise Got(orig(*a, **k))
scene._person_figure = capture
os.makedirs(dst, exist_ok=True)
if not os.path.exists(f"{dst}/images"):
    os.symlink("/work/data/synth/images", f"{dst}/images")
out, bad = [], 0
for line in open(f"{src}/labels.jsonl"):
    r = json.loads(line)
    try:
        scene.render_sample(r["seed"], r["split"], opts[r["split"]])
        raise RuntimeError("no figure")
    except Got as got:
        fig, none_pose, body = got.args[0]
    pts = {1: [], -1: []}
    for p in fig.prims:
        if p.part not in (B.PART_HAND, B.PART_FINGER):
            continue
        lo, hi = p.aabb()
        centre_body = fig.R.T @ (0.5 * (lo + hi) - fig.T)
        pts[1 if centre_body[0] > 0 else -1] += [lo, hi]
    side = 1 if r["arm"] == "right" else -1
    c = r["camera"]
    cam = Camera(c["fx"], c["fy"], c["cx"], c["cy"], c["width"], c["height"], c["height_m"], c["pitch_rad"], c.get("roll_rad", 0.0))
    lo, hi = np.min(pts[side], 0), np.max(pts[side], 0)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    uv = cam.project_world(corners)
    (u0, v0), (u1, v1) = uv.min(0), uv.max(0)
    s = max(2.2 * max(u1 - u0, v1 - v0), 8.0)
    cu, cv = (u0 + u1) / 2, (v0 + v1) / 2
    q = {k: v for k, v in r.items() if k not in ("hr_image", "hr_crop")}; q["person_box"] = [cu - s / 2, cv - s / 2, s, s]; q["hand_extent_px"] = [u1 - u0, v1 - v0]
    x, y, w, h = q["person_box"]
    if x + w <= 0 or y + h <= 0 or x >= 640 or y >= 480:
        bad += 1; continue
    out.append(q)
with open(f"{dst}/labels.jsonl", "w") as f:
    for q in out:
        f.write(json.dumps(q) + "\n")
print(len(out), "records,", bad, "hands outside the frame")
