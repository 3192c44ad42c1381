#!/usr/bin/python3
"""Links one split of a dataset folder into another (symlinked images, appended label lines), so a
train split generated apart (hand24's clutter records) validates on the same val records as the
folder it came beside (hand23). Session 10.
  /usr/bin/python3 training/experiments/2026-12-hands/link_split.py --src /work/data/synth --dst /work/data/clutter --split val
--max-distance / --no-edge-cases keep only some records (session 11's /work/data/nearclean: the train
records of /work/data/mix closer than 10 m with no edge case, then val linked whole; its dst folder
needs a labels.jsonl, empty to begin with, and the src's generator.json copied beside it).
"""
import argparse
import json
import os


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--src", required=True)
    p.add_argument("--dst", required=True)
    p.add_argument("--split", default="val")
    p.add_argument("--max-distance", type=float, help="only records closer than this (m)")
    p.add_argument("--no-edge-cases", action="store_true", help="only records without an edge case")
    a = p.parse_args()
    with open(os.path.join(a.dst, "labels.jsonl"), encoding="utf-8") as f:
        present = {json.loads(line)["image"] for line in f if line.strip()}
    linked = 0
    with open(os.path.join(a.src, "labels.jsonl"), encoding="utf-8") as f, \
            open(os.path.join(a.dst, "labels.jsonl"), "a", encoding="utf-8") as out:
        for line in f:
            r = json.loads(line)
            if r["split"] != a.split or r["image"] in present:
                continue
            if a.max_distance is not None and not r["distance_m"] < a.max_distance:
                continue
            if a.no_edge_cases and r.get("edge_cases"):
                continue
            for key in ("image", "hr_image"):
                if r.get(key):
                    target = os.path.join(a.dst, r[key])
                    os.makedirs(os.path.dirname(target), exist_ok=True)
                    if not os.path.lexists(target):
                        os.symlink(os.path.abspath(os.path.join(a.src, r[key])), target)
            out.write(line)
            linked += 1
    print(f"linked {linked} {a.split} records of {a.src} into {a.dst}")


if __name__ == "__main__":
    main()
