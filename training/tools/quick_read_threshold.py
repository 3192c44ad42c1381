"""The hand stage's quick read, from two evaluations of one split: the quick pair's answer stands where
its top probability is at least the threshold, the full pair's elsewhere. Prints, per threshold, the
share of records the full pair reads, the accuracy, the records won or lost against the full pair
alone, and `none` records read as a gesture (any confidence / at 0.8 or more, the behaviour filter's).
Choose the threshold on val (models/recognizer.json `hand_quick_read.min_confidence`), then read test.

  python3 -m training.evaluate --data DATA --split val --cache CACHE --mirror-read off \\
      --hand-locator models/single_locator/hand_locator.onnx \\
      --hand-classifier models/single_locator/hand_classifier.onnx --out-probabilities quick.npy
  python3 -m training.evaluate --data DATA --split val --cache CACHE \\
      --hand-locator models/hand_locator.onnx --hand-classifier models/hand_classifier.onnx \\
      --out-probabilities full.npy
  python3 -m training.tools.quick_read_threshold --data DATA --split val --quick quick.npy --full full.npy

The probability files are evaluate.py --out-probabilities (one row per record of the split, in label
file order). --choose prints the lowest threshold of the list at which the split keeps the full pair's
accuracy (1 where none does: every frame is then passed on); --write-manifest M puts it in manifest M's
hand_quick_read.min_confidence."""
import argparse
import json
import os

import numpy as np

from training.urgr_train.gestures import GESTURES

ACTION_CONFIDENCE = 0.8  # config/behavior.yaml's confidence_threshold: what the behaviour layer acts on


def labels_of(data, split):
    with open(os.path.join(data, "labels.jsonl")) as f:
        records = [r for r in map(json.loads, f) if r["split"] == split]
    if not records:
        raise SystemExit(f"quick_read_threshold: no {split!r} records in {data}")
    return np.array([GESTURES.index(r["gesture"]) for r in records])


def quick_read(quick, full, threshold):
    """Predictions, confidences and which records the full pair read, at `threshold`."""
    passed_on = quick.max(1) < threshold
    predictions = np.where(passed_on, full.argmax(1), quick.argmax(1))
    confidences = np.where(passed_on, full.max(1), quick.max(1))
    return predictions, confidences, passed_on


def table(truth, quick, full, thresholds):
    none = truth == GESTURES.index("none")
    full_right = int((full.argmax(1) == truth).sum())
    rows = []
    for t in thresholds:
        predictions, confidences, passed_on = quick_read(quick, full, t)
        right = int((predictions == truth).sum())
        false_gestures = none & (predictions != GESTURES.index("none"))
        rows.append({"threshold": t, "passed_on": float(passed_on.mean()), "accuracy": right / len(truth),
                     "against_full": right - full_right, "none_as_gesture": int(false_gestures.sum()),
                     "none_as_gesture_acted": int((false_gestures & (confidences >= ACTION_CONFIDENCE)).sum())})
    return rows


def chosen_threshold(rows):
    """The lowest threshold whose accuracy is at least the full pair's; 1.0 when none is."""
    keeping = [r["threshold"] for r in rows if r["against_full"] >= 0]
    return min(keeping) if keeping else 1.0


def write_manifest(path, threshold):
    """Sets hand_quick_read.min_confidence of the manifest at `path`, keeping its other keys and order."""
    with open(path) as f:
        manifest = json.load(f)
    if not isinstance(manifest.get("hand_quick_read"), dict):
        raise SystemExit(f"quick_read_threshold: {path} has no hand_quick_read block to set")
    manifest["hand_quick_read"]["min_confidence"] = threshold
    with open(path, "w") as f:
        f.write(json.dumps(manifest, indent=2) + "\n")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True)
    parser.add_argument("--split", default="val")
    parser.add_argument("--quick", required=True, help="the quick pair's probabilities (.npy)")
    parser.add_argument("--full", required=True, help="the full pair's probabilities (.npy)")
    parser.add_argument("--thresholds", type=float, nargs="+", default=[0.7, 0.8, 0.85, 0.9, 0.95, 0.99])
    parser.add_argument("--out-json")
    parser.add_argument("--choose", action="store_true", help="print the chosen threshold (see above)")
    parser.add_argument("--write-manifest", metavar="MANIFEST", help="set the chosen threshold in this manifest")
    args = parser.parse_args(argv)
    truth = labels_of(args.data, args.split)
    quick, full = np.load(args.quick), np.load(args.full)
    for name, p in (("--quick", quick), ("--full", full)):
        if p.shape != (len(truth), len(GESTURES)):
            raise SystemExit(f"quick_read_threshold: {name} has shape {p.shape}, the {args.split} split "
                             f"{(len(truth), len(GESTURES))}")
    rows = table(truth, quick, full, args.thresholds)
    print(f"{len(truth)} {args.split} records; the full pair alone: {100 * (full.argmax(1) == truth).mean():.2f} %, "
          f"the quick pair alone: {100 * (quick.argmax(1) == truth).mean():.2f} %")
    print("| threshold | full pair reads | accuracy | records against the full pair | none read as a gesture (>= 0.8) |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['threshold']:g} | {100 * r['passed_on']:.1f} % | {100 * r['accuracy']:.2f} % | "
              f"{r['against_full']:+d} | {r['none_as_gesture']} ({r['none_as_gesture_acted']}) |")
    chosen = chosen_threshold(rows)
    if args.choose or args.write_manifest:
        print(f"chosen threshold: {chosen:g}")
    if args.write_manifest:
        write_manifest(args.write_manifest, chosen)
    if args.out_json:
        with open(args.out_json, "w") as f:
            json.dump({"split": args.split, "records": len(truth), "rows": rows, "chosen": chosen}, f, indent=1)


if __name__ == "__main__":
    main()
