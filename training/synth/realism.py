"""How human the renders look to nets trained on real people: the shipped body-pose net (MoveNet,
models/pose_estimator.onnx, run and decoded as the C++ runtime does it) on each record's labelled person
box, against the renderer's true joints (the label's "joints"), per distance bin; and, from
urgr_hand_placement --detector's output, how often the shipped detector's search finds the rendered user.

  python3 -m training.synth.realism --data DATA [--split val] [--limit N]
                                   [--placement-json F | --placement-records R] [--hqnet RUN/best.pt]
                                   [--crop-scale S] [--markdown]

Per bin: the wrists', elbows' and shoulders' median distance from the true joint over the person box
height; the share of wrists within one hand length (0.108 x the box height, a hand's length over
stature) with the net's own left/right, of every record and of the fully visible users (below), and
with either side (a net that takes the figure for one
seen from behind swaps its sides); the median wrist score. F (urgr_hand_placement --dataset DATA
--detector --out-json F) adds the detector's recall of the user: 1 - person_missed over the gesture
records of each bin; R (its --out-records R instead) adds it also over the fully visible users alone
(fully_visible(): nothing cuts or covers them), the records the realism targets are set on. --hqnet
adds the same table with HQ-Net in front of the pose where the runtime runs it (person box diagonal
under 230 px): the crop restored, the image upscaled around it (training.urgr_train.sr.hqnet_view).
Then the generator's targets (TARGETS, on fully visible users: the detector finds the user at 2-20 m,
the wrist within a hand length at 2-10 m and 10-20 m), each measured and how far short, and with R the
detector's recall per backdrop at 2-20 m: where its misses gather.
"""
import argparse
import json
import os
import sys

import cv2
import numpy as np

from training.urgr_train import sr
from training.urgr_train.tables import print_table
from training.urgr_train.pose_cache import PoseNet

REPO = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
BINS = [(2, 5), (5, 10), (10, 15), (15, 20), (20, 25), (25, 28)]
HAND_OVER_STATURE = 0.108
JOINTS = ("wrist", "elbow", "shoulder")


def bin_name(distance):
    for low, high in BINS:
        if distance < high:
            return f"{low}-{high}"
    return f"{BINS[-1][0]}-{BINS[-1][1]}"


def measure(records, folder, pose, hqnet=None, crop_scale=None):
    """Per bin: lists of errors (over box height) per joint, wrist hits (own side, either side), scores.
    With `hqnet`, the pose reads HQ-Net's view where the box diagonal is under the runtime's limit;
    crop_scale: the pose's square over the box (default: the model's sidecar)."""
    tally = {}
    for record in records:
        joints, box = record.get("joints"), record["person_box"]
        if not joints:
            continue
        image = cv2.imread(os.path.join(folder, record["image"]), cv2.IMREAD_COLOR)
        if image is None:
            raise SystemExit(f"realism: cannot read {record['image']}")
        factor = 1.0
        if hqnet is not None and float(np.hypot(box[2], box[3])) < sr.DEFAULT_SR_MAX_DIAG:
            image, view_box, factor = sr.hqnet_view(hqnet, image, box)
            found = pose(image, view_box, crop_scale)
            if found is not None:  # back to the frame's pixels (continuous coordinates scale as they are)
                found = {k: (x / factor, y / factor, score) for k, (x, y, score) in found.items()}
        else:
            found = pose(image, box, crop_scale)
        if found is None:
            continue
        height = float(box[3])
        t = tally.setdefault(bin_name(record["distance_m"]), {"records": 0, "own": [], "either": [], "scores": [],
                                                              "own_visible": [], **{j: [] for j in JOINTS}})
        visible = fully_visible(record)
        t["records"] += 1
        hand = HAND_OVER_STATURE * height

        def error(net_name, true_name):
            x, y, _ = found[net_name]
            u, v = joints[true_name]
            return float(np.hypot(x - u, y - v))

        for joint in JOINTS:
            for side in ("left", "right"):
                name = f"{side}_{joint}"
                if name in joints:
                    t[joint].append(error(name, name) / height)
        for side, other in (("left", "right"), ("right", "left")):
            name = f"{side}_wrist"
            if name not in joints:
                continue
            own = error(name, name)
            t["own"].append(own <= hand)
            if visible:
                t["own_visible"].append(own <= hand)
            t["either"].append(min(own, error(f"{other}_wrist", name)) <= hand)
            t["scores"].append(found[name][2])
    return tally


def fully_visible(record):
    """The user whole in the frame (the visible box is the amodal one) with no occluder or passer-by in
    front and the gesturing hand seen."""
    box, full = record.get("person_box"), record.get("person_box_full")
    if not box or not full or any(abs(a - b) > 1.0 for a, b in zip(box, full)):
        return False
    edge = set(record.get("edge_cases") or [])
    hand_visible = record.get("hand_visible")  # null for `none`: no gesturing hand to hide
    return not (edge & {"occluder", "passer"}) and (hand_visible is None or hand_visible >= 0.5)


def detector_hits(path, records):
    """(record, found) for each record urgr_hand_placement --out-records read (its gesture records)."""
    by_image = {r["image"]: r for r in records}
    hits = []
    with open(path) as f:
        for line in f:
            row = json.loads(line)
            record = by_image.get(row["image"])
            if record is not None:
                hits.append((record, not row.get("person_missed", False)))
    return hits


def backdrop_name(record):
    """A photo's id, else the kind of procedural scene (room, outdoor)."""
    return record["background"] if record.get("background_kind") == "photo" else record.get("background_kind")


# The targets, on fully visible users: (name, measure, distance range in m, goal).
TARGETS = (("detector finds the user", "detector", (2, 20), 0.90),
           ("wrist within a hand length (own side)", "wrist", (2, 10), 0.90),
           ("wrist within a hand length (own side)", "wrist", (10, 20), 0.70))


def target_rows(tally, hits):
    """Each target's (name, range, measured share or None, count, goal) over the fully visible users."""
    rows = []
    for name, kind, (low, high), goal in TARGETS:
        if kind == "detector":
            values = [hit for record, hit in hits if low <= record["distance_m"] < high and fully_visible(record)]
        else:
            values = [v for (b_low, b_high) in BINS if low <= b_low and b_high <= high
                      for v in tally.get(f"{b_low}-{b_high}", {}).get("own_visible", [])]
        rows.append((name, (low, high), float(np.mean(values)) if values else None, len(values), goal))
    return rows


def recall_by_backdrop(hits, low=2, high=20):
    """{backdrop: (recall, count)} of the fully visible users at low-high m: where the detector's misses gather."""
    found = {}
    for record, hit in hits:
        if low <= record["distance_m"] < high and fully_visible(record):
            found.setdefault(backdrop_name(record), []).append(hit)
    return {name: (float(np.mean(v)), len(v)) for name, v in sorted(found.items())}


def recall_from_records(path, records):
    """Per bin, (recall over every gesture record read, recall over the fully visible ones, count of
    those) from urgr_hand_placement --out-records."""
    found = {}
    for record, hit in detector_hits(path, records):
        name = bin_name(record["distance_m"])
        found.setdefault(name, {"all": [], "visible": []})["all"].append(hit)
        if fully_visible(record):
            found[name]["visible"].append(hit)
    return {name: (float(np.mean(v["all"])) if v["all"] else None,
                   float(np.mean(v["visible"])) if v["visible"] else None, len(v["visible"]))
            for name, v in found.items()}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True, help="a dataset folder whose labels carry joints (synth.generate)")
    parser.add_argument("--split", default="all", help="records of this split (default: all)")
    parser.add_argument("--limit", type=int, default=0, help="at most this many records (0: all)")
    parser.add_argument("--model", default=os.path.join(REPO, "models", "pose_estimator.onnx"))
    parser.add_argument("--placement-json", help="urgr_hand_placement --detector --out-json F: the detector's recall")
    parser.add_argument("--placement-records",
                        help="urgr_hand_placement --detector --out-records R: the recall, also of fully visible users")
    parser.add_argument("--crop-scale", type=float, help="the pose's square crop over the box (default: the sidecar's)")
    parser.add_argument("--hqnet", help="an HQ-Net checkpoint (train_hqnet.py): the table again with it in front")
    parser.add_argument("--out-json", help="also write the table as JSON")
    parser.add_argument("--markdown", action="store_true")
    args = parser.parse_args()

    records = []
    with open(os.path.join(args.data, "labels.jsonl")) as f:
        for line in f:
            record = json.loads(line)
            if args.split == "all" or record.get("split") == args.split:
                records.append(record)
    if args.limit:
        records = records[:args.limit]
    if not any(r.get("joints") for r in records):
        raise SystemExit(f"realism: no record of {args.data} has joints (render it with synth.generate)")
    pose = PoseNet(args.model)
    tallies = [("bicubic", measure(records, args.data, pose, crop_scale=args.crop_scale))]
    if args.hqnet:
        tallies.append(("HQ-Net", measure(records, args.data, pose, sr.load_hqnet_view(args.hqnet), args.crop_scale)))
    if args.placement_json and args.placement_records:
        parser.error("give --placement-json or --placement-records, not both")
    placement = {}
    if args.placement_json:
        with open(args.placement_json) as f:
            placement = {name: (None if b.get("person_missed") is None else 1 - b["person_missed"], None, 0)
                         for name, b in json.load(f).get("bins", {}).items()}
    elif args.placement_records:
        placement = recall_from_records(args.placement_records, records)

    header = ["upscaling", "bin (m)", "records", "wrist / elbow / shoulder error (median, / box height)",
              "wrist within a hand length (own side)", "(fully visible)", "(either side)", "wrist score",
              "detector finds the user",
              "(fully visible)"]
    rows, report = [], {}
    for upscaling, tally in tallies:
        for low, high in BINS:
            name = f"{low}-{high}"
            if name not in tally:
                continue
            t = tally[name]
            errors = " / ".join(f"{np.median(t[j]):.3f}" for j in JOINTS)
            recall, visible_recall, visible = placement.get(name, (None, None, 0))
            recall_text = "-" if recall is None else f"{100 * recall:.1f} %"
            visible_text = "-" if visible_recall is None else f"{100 * visible_recall:.1f} % of {visible}"
            own_visible = (f"{100 * np.mean(t['own_visible']):.1f} % of {len(t['own_visible'])}"
                           if t["own_visible"] else "-")
            rows.append([upscaling, name, str(t["records"]), errors, f"{100 * np.mean(t['own']):.1f} %", own_visible,
                         f"{100 * np.mean(t['either']):.1f} %", f"{np.median(t['scores']):.2f}", recall_text,
                         visible_text])
            report.setdefault(upscaling, {})[name] = {
                "records": t["records"], **{f"{j}_median_error": float(np.median(t[j])) for j in JOINTS},
                "wrist_within_hand_own_side": float(np.mean(t["own"])),
                "wrist_within_hand_either_side": float(np.mean(t["either"])),
                "wrist_within_hand_own_side_fully_visible":
                    float(np.mean(t["own_visible"])) if t["own_visible"] else None,
                "fully_visible_wrists": len(t["own_visible"]),
                "wrist_score_median": float(np.median(t["scores"])),
                "detector_recall": recall, "detector_recall_fully_visible": visible_recall,
                "fully_visible_records": visible}
    print_table(header, rows, args.markdown)
    # The targets and, with the detector's records, where its misses gather (bicubic: the runtime's default).
    hits = detector_hits(args.placement_records, records) if args.placement_records else []
    targets = target_rows(tallies[0][1], hits)
    target_table = []
    for name, (low, high), share, count, goal in targets:
        if share is None:
            continue
        target_table.append([name, f"{low}-{high}", f"{100 * share:.1f} % of {count}", f"{100 * goal:.0f} %",
                             "met" if share >= goal else f"{100 * (goal - share):.1f} points short"])
    print()
    print_table(["target (fully visible users)", "m", "measured", "goal", ""], target_table, args.markdown)
    by_backdrop = recall_by_backdrop(hits)
    if by_backdrop:
        print()
        print_table(["backdrop", "detector finds the fully visible user, 2-20 m"],
                    [[name, f"{100 * r:.1f} % of {n}"] for name, (r, n) in by_backdrop.items()], args.markdown)
    if args.out_json:
        with open(args.out_json, "w") as f:
            json.dump({"data": args.data, "bins": report,
                       "targets": [{"name": name, "range_m": [low, high], "measured": share, "count": count,
                                    "goal": goal} for name, (low, high), share, count, goal in targets],
                       "detector_by_backdrop_2_20m": {k: {"recall": r, "count": n} for k, (r, n) in by_backdrop.items()}},
                      f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
