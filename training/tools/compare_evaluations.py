#!/usr/bin/python3
"""Side-by-side table of several `training.evaluate --out-json` reports: one column per report, one
row per measure (overall accuracy, distance bins, arms, arm placements, backdrops, the hand located,
NONE read as a gesture at a confidence), so models trained on different data, or one model on several
test splits, read in one table. A row shows the sample count where it differs between columns.

  python3 -m training.tools.compare_evaluations NAME=EVAL.json [NAME=EVAL.json ...] [--markdown]
      [--rows overall,bins,arms,placements,backgrounds,photos,edge_cases,hand,none]
"""
import argparse
import json
import sys

from training.urgr_train.tables import print_table

ROW_GROUPS = ("overall", "bins", "arms", "placements", "backgrounds", "photos", "edge_cases", "hand", "none")
DEFAULT_ROWS = ("overall", "bins", "arms", "placements", "hand", "none")
# evaluate.py's JSON: group -> (its key in the classification block, the row label's prefix)
_BREAKDOWNS = {
    "bins": ("per_distance_bin", ""),
    "arms": ("per_arm", "arm: "),
    "placements": ("per_arm_placement", "arm placement: "),
    "backgrounds": ("per_background_kind", "background: "),
    "photos": ("per_photo", "photo: "),
    "edge_cases": ("per_edge_case", "edge case: "),
}


def _classification(report, name):
    block = report.get("classification")
    if not isinstance(block, dict) or "accuracy" not in block:
        raise ValueError("%s: not a training.evaluate report with a classification block" % name)
    return block


def _keys_in_order(blocks, key):
    """The keys of every block's `key` mapping, each once, in the order the blocks first give them."""
    return list(dict.fromkeys(name for b in blocks for name in b.get(key, {})))


def comparison_rows(reports, groups=DEFAULT_ROWS):
    """reports: [(name, evaluate JSON)]. Returns [(row label, [cell per report])]; a cell is
    (value in 0..1 or None, sample count or None)."""
    blocks = [_classification(report, name) for name, report in reports]
    rows = []
    for group in groups:
        if group not in ROW_GROUPS:
            raise ValueError("unknown row group %r (one of %s)" % (group, ", ".join(ROW_GROUPS)))
        if group == "overall":
            rows.append(("overall", [(b["accuracy"], b.get("count")) for b in blocks]))
        elif group == "hand":
            rows.append(("hand located (gesture samples)", [(b.get("hand_hit_rate"), None) for b in blocks]))
        elif group == "none":
            for t in sorted(_keys_in_order(blocks, "selective"), key=float):
                rows.append(("NONE read as a gesture, confidence >= %s" % t,
                             [(b.get("selective", {}).get(t, {}).get("none_read_as_gesture"), None) for b in blocks]))
        else:
            key, prefix = _BREAKDOWNS[group]
            labels = _keys_in_order(blocks, key)
            for label in labels if group == "bins" else sorted(labels):
                cells = []
                for b in blocks:
                    entry = b.get(key, {}).get(label)
                    cells.append((entry["accuracy"], entry["count"]) if entry else (None, None))
                rows.append((prefix + label, cells))
    return rows


def format_cell(value, count, show_count):
    if value is None:
        return "-"
    text = "%.1f %%" % (100.0 * value)
    return "%s (%d)" % (text, count) if show_count and count is not None else text


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("reports", nargs="+", metavar="NAME=EVAL.json")
    ap.add_argument("--rows", default=",".join(DEFAULT_ROWS),
                    help="row groups, comma-separated, from: " + ",".join(ROW_GROUPS))
    ap.add_argument("--markdown", action="store_true", help="a Markdown table (default: tab-separated)")
    args = ap.parse_args(argv)
    reports = []
    for spec in args.reports:
        name, sep, path = spec.partition("=")
        if not sep or not name or not path:
            ap.error("expected NAME=EVAL.json, got %r" % spec)
        try:
            with open(path) as f:
                reports.append((name, json.load(f)))
        except (OSError, ValueError) as e:
            ap.error("%s: %s" % (path, e))
    try:
        rows = comparison_rows(reports, [g for g in args.rows.split(",") if g])
    except ValueError as e:
        ap.error(str(e))
    table = []
    for label, cells in rows:
        counts = {c for _, c in cells if c is not None}
        table.append([label] + [format_cell(v, c, len(counts) > 1) for v, c in cells])
    print_table(["rows"] + [name for name, _ in reports], table, markdown=args.markdown)
    return 0


if __name__ == "__main__":
    sys.exit(main())
