#!/usr/bin/python3
"""Adds `hand_box` (the gesturing hand, [x, y, w, h] frame pixels, amodal; null for NONE) to the records
of a generated dataset that predate it. The same seed gives the same figure, so each record's seed is
posed again with the split's options from generator.json; nothing is rendered (~200 records/s).

  /usr/bin/python3 -m training.synth.add_hand_boxes --data DATASET [--out labels_with_hands.jsonl]
Without --out, labels.jsonl is replaced atomically (crop caches keyed on it are rebuilt on next use).
"""
import argparse
import json
import os

from training.synth import scene


def options_by_split(generator_json):
    """{split: scene.Options} from generator.json ('<split>/<base seed>' entries); a split generated
    with two different option sets is refused, since a record does not say which one made it."""
    with open(generator_json, encoding="utf-8") as f:
        entries = json.load(f)
    found = {}
    for key, entry in entries.items():
        split, options = key.split("/")[0], entry["options"]
        if split in found and found[split] != options:
            raise SystemExit(f"add_hand_boxes: {generator_json} has two option sets for split {split!r}")
        found[split] = options
    return {split: scene.Options(o["distance_min"], o["distance_max"], o["hr_size"], o["edge_p"],
                                 tuple(o["force_edge"]), o["gesture"], o["arm"], o["photo_fraction"],
                                 figure=o.get("figure", 1))
            for split, o in found.items()}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True, help="dataset folder with labels.jsonl and generator.json")
    parser.add_argument("--out", help="labels file to write (default: replace DATA/labels.jsonl)")
    args = parser.parse_args(argv)
    labels = os.path.join(args.data, "labels.jsonl")
    generator_json = os.path.join(args.data, "generator.json")
    for path in (labels, generator_json):
        if not os.path.isfile(path):
            raise SystemExit(f"add_hand_boxes: no {path}")
    options = options_by_split(generator_json)
    out = args.out or labels
    tmp = f"{out}.tmp{os.getpid()}"
    added = 0
    with open(labels, encoding="utf-8") as src, open(tmp, "w", encoding="utf-8") as dst:
        for line_no, line in enumerate(src, 1):
            if not line.strip():
                continue
            record = json.loads(line)
            if "hand_box" not in record:
                if record.get("split") not in options:
                    raise SystemExit(f"add_hand_boxes: {labels}:{line_no}: split {record.get('split')!r} is not in "
                                     f"{generator_json}")
                posed = scene.render_sample(record["seed"], record["split"], options[record["split"]],
                                            hand_box_only=True)
                record["hand_box"] = posed["hand_box"]
                added += 1
            dst.write(json.dumps(record) + "\n")
    os.replace(tmp, out)
    print(f"{out}: hand_box added to {added} records")


if __name__ == "__main__":
    main()
