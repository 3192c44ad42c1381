#!/usr/bin/python3
"""Would an "onset" rule stop false actions on still scenes, and what would it cost? (session 19)

The behaviour filter (urgr::GestureFilter: k of the last n frames confident, re-armed after
release_frames without the gesture) starts with every gesture armed, so a still object read as a
gesture frame after frame acts once (the bean-bag chair of models/README.md, 'A lower detector
threshold ...'). The rule studied here: a gesture may act for a user only once that user has been
read *without* it (top read another class, any confidence) for release_frames read frames, i.e. the
robot acts only on a gesture it saw begin. Identity is not in urgr_eval's frames.csv, so a proxy
stands for it: a new user after --gap frames without a user (the tracker's max_missed, 8), and, with
--new-user-per-view, whenever the frame id's prefix before the first '_' changes (still views).

Replays urgr_eval's frames.csv (run with --behavior) with and without the rule. The plain replay is a
Python copy of the C++ filter, so it is checked against the report.json beside each frames.csv (its
run.behavior_replay.triggers, whose k, n, release and threshold it also takes): a mismatch is an error.
Usage: onset_rule_study.py REPORT_DIR [REPORT_DIR ...] [--gap 8] [--new-user-per-view]
"""
import argparse
import csv
import json
import os
import sys

GESTURES = ["none", "pointing", "thumbs_down", "thumbs_up", "stop", "beckoning"]


def replay(rows, params, onset, gap, new_user_per_view):
    """Actions (frame index, gesture fired, true gesture) the filter lets through, NONE left out."""
    k, n, release, threshold = params
    history, armed = [], {g: True for g in GESTURES}
    read_without = {g: 0 for g in GESTURES}
    begun = {g: False for g in GESTURES}
    frames_missing, view, actions = 0, None, []
    for i, row in enumerate(rows):
        if row["dropped"] == "1":
            continue
        read = row["user_found"] == "1" and row["classified"] == "1"
        gesture = row["predicted_gesture"] if read else "none"
        confidence = float(row["confidence"] or 0) if read else 0.0
        if read:
            this_view = row["id"].split("_")[0] if new_user_per_view else None
            if frames_missing >= gap or this_view != view:  # another user, by the proxy
                read_without = {g: 0 for g in GESTURES}
                begun = {g: False for g in GESTURES}
            frames_missing, view = 0, this_view
            for g in GESTURES:
                read_without[g] = read_without[g] + 1 if gesture != g else 0
                begun[g] = begun[g] or read_without[g] >= release
        else:
            frames_missing += 1
        # urgr::GestureFilter::push, as in src/core/behavior.cpp (a frame without a user: NONE at 0).
        history.append(gesture if confidence >= threshold else None)
        history = history[-max(n, release):]
        for g in GESTURES:
            if armed[g] or len(history) < release:
                continue
            if all(h != g for h in history[-release:]) and sum(h == g for h in history[-n:]) < k:
                armed[g] = True
        stable = next((g for g in GESTURES if sum(h == g for h in history[-n:]) >= k), None)
        if stable is None or not armed[stable]:
            continue
        if onset and stable != "none" and not begun[stable]:
            continue  # stable, but never seen to begin for this user: stays armed, does not act
        armed[stable] = False
        if stable != "none":
            actions.append((i, stable, row["true_gesture"]))
    return actions


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("reports", nargs="+", help="urgr_eval --out folders (frames.csv + report.json, run with --behavior)")
    p.add_argument("--gap", type=int, default=8, help="frames without a user after which the user counts as new")
    p.add_argument("--new-user-per-view", action="store_true",
                   help="a new user whenever the frame id's prefix before '_' changes (still-view datasets)")
    args = p.parse_args()
    print("%-40s %-34s %s" % ("report", "filter as shipped", "with the onset rule"))
    for folder in args.reports:
        with open(os.path.join(folder, "frames.csv")) as f:
            rows = list(csv.DictReader(f))
        with open(os.path.join(folder, "report.json")) as f:
            behavior = json.load(f)["run"].get("behavior_replay")
        if not behavior:
            print("%-40s skipped: report.json has no behavior_replay (run urgr_eval with --behavior)"
                  % os.path.basename(os.path.normpath(folder)))
            continue
        params = (behavior["agreement_k"], behavior["agreement_n"], behavior["release_frames"],
                  behavior["confidence_threshold"])
        plain = replay(rows, params, False, args.gap, args.new_user_per_view)
        if len(plain) != behavior["triggers"]:
            sys.exit("%s: this replay lets %d actions through, urgr_eval's %d: the Python copy of the filter "
                     "no longer matches src/core/behavior.cpp" % (folder, len(plain), behavior["triggers"]))
        onset = replay(rows, params, True, args.gap, args.new_user_per_view)
        cells = []
        for actions in (plain, onset):
            right = sum(a[1] == a[2] for a in actions)
            on_none = sum(a[2] == "none" for a in actions)
            cells.append("%d actions (%d = label, %d on NONE)" % (len(actions), right, on_none))
        print("%-40s %-34s %s" % (os.path.basename(os.path.normpath(folder)), cells[0], cells[1]))


if __name__ == "__main__":
    main()
