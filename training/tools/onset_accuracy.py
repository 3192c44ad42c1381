"""Accuracy of an urgr_eval run on a clip made with make_clip --onset, by how far the arm was raised:
the held frames (onset 1), the rise and fall above and below half way, and the pauses (none).

  python3 -m training.tools.onset_accuracy --clip CLIP --runs EVAL_DIR [EVAL_DIR ...]

CLIP: the clip folder (its labels.jsonl has 'onset' per frame); EVAL_DIR: urgr_eval --out folders
(their frames.csv). Prints one line per run."""
import argparse
import csv
import json
import os
import sys


def bucket(label, gesture):
    if gesture == "none":
        return "none"
    onset = label.get("onset", 1.0)
    if onset >= 1.0:
        return "held"
    return "rising or falling, >= 1/2" if onset >= 0.5 else "rising or falling, < 1/2"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--clip", required=True)
    parser.add_argument("--runs", nargs="+", required=True)
    args = parser.parse_args(argv)
    with open(os.path.join(args.clip, "labels.jsonl")) as f:
        labels = {r["image"]: r for r in map(json.loads, f)}
    for run in args.runs:
        with open(os.path.join(run, "frames.csv")) as f:
            rows = list(csv.DictReader(f))
        buckets = {}
        for row in rows:
            if row["id"] not in labels:
                raise SystemExit(f"onset_accuracy: {row['id']} of {run} is not a frame of {args.clip}")
            buckets.setdefault(bucket(labels[row["id"]], row["true_gesture"]), []).append(int(row["correct"]))
        correct = [int(r["correct"]) for r in rows]
        parts = [f"{name} {100 * sum(v) / len(v):.1f} % of {len(v)}" for name, v in sorted(buckets.items())]
        print(f"{os.path.basename(os.path.normpath(run))}: all {100 * sum(correct) / len(correct):.1f} % of "
              f"{len(correct)}; " + "; ".join(parts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
