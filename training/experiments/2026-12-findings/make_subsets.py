#!/usr/bin/python3
"""The label files the 'Findings' runs used (training/README.md), over /work/data/synth (train+val only):
work = all train+val; near = 2-10 m; near4 = near, the four hand-shape gestures; hrframe = the zoomed-lens
renders as frames with person_box mapped into them (an upper bound, not a deployable input)."""
import json, os
S = "/work/data/synth"
rs = [json.loads(l) for l in open(f"{S}/labels.jsonl")]
tv = [r for r in rs if r["split"] in ("train", "val")]
def write(name, records):
    os.makedirs(f"/work/data/{name}", exist_ok=True)
    for sub in ("images", "hr"):
        if not os.path.exists(f"/work/data/{name}/{sub}"):
            os.symlink(f"{S}/{sub}", f"/work/data/{name}/{sub}")
    with open(f"/work/data/{name}/labels.jsonl", "w") as f:
        for r in records:
            f.write(json.dumps(r) + "\n")
write("work", tv)
near = [r for r in tv if 2 <= r["distance_m"] < 10]
write("near", near)
write("near4", [r for r in near if r["gesture"] in ("thumbs_up", "thumbs_down", "stop", "beckoning")])
hr = []
for r in tv:
    hx, hy, hw, hh = r["hr_crop"]; W, H = r["hr_size"]; x, y, w, h = r["person_box"]
    q = {k: v for k, v in r.items() if k not in ("hr_image", "hr_crop")}
    q["image"] = r["hr_image"]
    sx, sy = W / hw, H / hh
    q["person_box"] = [(x - hx) * sx, (y - hy) * sy, w * sx, h * sy]
    hr.append(q)
write("hrframe", hr)
write("hrnear4", [q for q in hr if 2 <= q["distance_m"] < 10 and q["gesture"] in ("thumbs_up", "thumbs_down", "stop", "beckoning")])
write("far4", [r for r in tv if r["distance_m"] >= 10 and r["gesture"] in ("thumbs_up", "thumbs_down", "stop", "beckoning")])
