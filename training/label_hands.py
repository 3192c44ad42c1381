#!/usr/bin/python3
"""Labels the gesturing hand (`hand_box`) of recorded gesture frames, so that a lab can train the hand
stage on its own recordings (models/README.md 'Retraining on your own recordings').

recorder_node writes, with the hand stage running, where its hand locator put the hand
(`hand_proposal`). This tool shows each gesture record that has no `hand_box` yet, zoomed on the
person, with the proposal drawn, and takes one answer per record:

  drag with the mouse   draw the hand's box (the box's centre is what training uses)
  Enter or space        keep the drawn box; with none drawn, accept the proposal (a square of
                        --proposal-side x the person box height around its centre)
  n                     the hand is not visible (hand_box null: the locator learns nothing from it)
  s                     skip for now         b  back to the previous record        q  quit

Every answer is written at once: labels.jsonl is replaced atomically, and the first run keeps the
file as it was in labels.jsonl.orig. Records keep every other key. `hand_box_by` says where each box
came from ("labeller", or "labeller accepted hand_proposal"), so a lab can audit or drop the
accepted proposals later: a locator trained on its own guesses learns nothing new.

  /usr/bin/python3 -m training.label_hands --data ~/urgr_data              # label
  /usr/bin/python3 -m training.label_hands --data ~/urgr_data --status     # counts only, no window
Run it on /usr/bin/python3 (Debian's OpenCV with its GUI)."""
import argparse
import json
import os
import sys

GESTURE_NONE = "none"
PROPOSAL_SOURCE = "labeller accepted hand_proposal"
LABELLER_SOURCE = "labeller"


def read_records(path):
    """The records of a labels.jsonl, in order (blank lines dropped). Raises ValueError naming the line."""
    if not os.path.isfile(path):
        raise FileNotFoundError(f"label_hands: no labels file {path}")
    records = []
    with open(path, encoding="utf-8") as f:
        for line_no, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                record = json.loads(line)
            except json.JSONDecodeError as err:
                raise ValueError(f"label_hands: {path}:{line_no}: not JSON ({err})") from None
            if not isinstance(record, dict) or "gesture" not in record or "image" not in record:
                raise ValueError(f"label_hands: {path}:{line_no}: a record needs 'image' and 'gesture'")
            records.append(record)
    return records


def write_records(path, records):
    """Replaces labels.jsonl atomically (a killed run leaves the old or the new file, never half of
    one); the first write keeps the original as labels.jsonl.orig."""
    original = path + ".orig"
    if not os.path.exists(original):
        with open(path, "rb") as src, open(original, "wb") as dst:
            dst.write(src.read())
    temporary = path + ".tmp"
    with open(temporary, "w", encoding="utf-8") as f:
        for record in records:
            f.write(json.dumps(record) + "\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(temporary, path)


def pending(records):
    """Indices of the gesture records that have no answer yet (no `hand_box` key; null is an answer)."""
    return [i for i, r in enumerate(records) if r["gesture"] != GESTURE_NONE and "hand_box" not in r]


def proposal_box(record, side_over_box_height):
    """The proposal as a hand box: a square of side_over_box_height x the person box height around the
    proposal's centre; None without a proposal or a person box."""
    proposal, person = record.get("hand_proposal"), record.get("person_box")
    if not proposal or not person:
        return None
    cx, cy = (float(v) for v in proposal["centre"])
    side = side_over_box_height * float(person[3])
    return [cx - side / 2.0, cy - side / 2.0, side, side]


def apply_answer(record, answer, side_over_box_height):
    """Writes one answer into the record (in place) and returns it.
    answer: ("box", [x, y, w, h]) | ("proposal",) | ("hidden",)."""
    kind = answer[0]
    if kind == "box":
        x, y, w, h = (float(v) for v in answer[1])
        if w <= 0 or h <= 0:
            raise ValueError(f"label_hands: a hand box needs w, h > 0, got {answer[1]}")
        record["hand_box"], record["hand_box_by"] = [x, y, w, h], LABELLER_SOURCE
    elif kind == "proposal":
        box = proposal_box(record, side_over_box_height)
        if box is None:
            raise ValueError(f"label_hands: {record['image']} has no hand_proposal (or no person_box) to accept")
        record["hand_box"], record["hand_box_by"] = box, PROPOSAL_SOURCE
    elif kind == "hidden":
        record["hand_box"], record["hand_box_by"] = None, LABELLER_SOURCE
    else:
        raise ValueError(f"label_hands: unknown answer {answer!r}")
    return record


def status(records):
    gestures = [r for r in records if r["gesture"] != GESTURE_NONE]
    labelled = [r for r in gestures if r.get("hand_box") is not None]
    todo = pending(records)
    return {
        "records": len(records),
        "gesture records": len(gestures),
        "hand_box labelled": len(labelled),
        "of those, accepted proposals": sum(r.get("hand_box_by") == PROPOSAL_SOURCE for r in labelled),
        "hand not visible": sum("hand_box" in r and r["hand_box"] is None for r in gestures),
        "still to label": len(todo),
        "still to label, with a proposal": sum("hand_proposal" in records[i] for i in todo),
    }


class View:
    """The zoomed window: the person box grown by `margin` on each side, scaled to `height` px.
    Maps between frame and window pixels."""

    def __init__(self, frame_shape, person_box, height, margin):
        fh, fw = frame_shape[:2]
        x, y, w, h = person_box if person_box else (0, 0, fw, fh)
        grow = margin * max(w, h)
        self.x0, self.y0 = max(0, int(x - grow)), max(0, int(y - grow))
        self.x1, self.y1 = min(fw, int(x + w + grow + 1)), min(fh, int(y + h + grow + 1))
        self.scale = height / max(1, self.y1 - self.y0)

    def to_window(self, x, y):
        return int(round((x - self.x0) * self.scale)), int(round((y - self.y0) * self.scale))

    def to_frame(self, u, v):
        return self.x0 + u / self.scale, self.y0 + v / self.scale


def label_interactively(folder, records, todo, args):
    import cv2

    path = os.path.join(folder, "labels.jsonl")
    window = "urgr label_hands"
    cv2.namedWindow(window, cv2.WINDOW_AUTOSIZE)
    drag = {"start": None, "end": None}

    def on_mouse(event, u, v, flags, param):
        if event == cv2.EVENT_LBUTTONDOWN:
            drag["start"], drag["end"] = (u, v), (u, v)
        elif event == cv2.EVENT_MOUSEMOVE and drag["start"] is not None and flags & cv2.EVENT_FLAG_LBUTTON:
            drag["end"] = (u, v)
        elif event == cv2.EVENT_LBUTTONUP and drag["start"] is not None:
            drag["end"] = (u, v)

    cv2.setMouseCallback(window, on_mouse)
    position = 0
    while 0 <= position < len(todo):
        index = todo[position]
        record = records[index]
        frame = cv2.imread(os.path.join(folder, record["image"]), cv2.IMREAD_COLOR)
        if frame is None:
            print(f"label_hands: cannot read {record['image']}: skipped", file=sys.stderr)
            position += 1
            continue
        view = View(frame.shape, record.get("person_box"), args.window_height, args.margin)
        zoomed = cv2.resize(frame[view.y0:view.y1, view.x0:view.x1], None, fx=view.scale, fy=view.scale,
                            interpolation=cv2.INTER_NEAREST)  # the far user's hand is a few pixels: show them
        drag["start"] = drag["end"] = None
        proposal = proposal_box(record, args.proposal_side)
        while True:
            shown = zoomed.copy()
            if record.get("person_box"):
                x, y, w, h = record["person_box"]
                cv2.rectangle(shown, view.to_window(x, y), view.to_window(x + w, y + h), (0, 200, 0), 1)
            if proposal:
                x, y, w, h = proposal
                cv2.rectangle(shown, view.to_window(x, y), view.to_window(x + w, y + h), (0, 200, 255), 1)
            if drag["start"] and drag["end"] and drag["start"] != drag["end"]:
                cv2.rectangle(shown, drag["start"], drag["end"], (255, 80, 0), 2)
            text = (f"{position + 1}/{len(todo)} {record['gesture']} {record.get('arm') or ''} "
                    f"{record.get('distance_m')} m  drag=box Enter=keep n=hidden s=skip b=back q=quit")
            cv2.putText(shown, text, (5, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
            cv2.imshow(window, shown)
            key = cv2.waitKey(30) & 0xFF
            answer = None
            if key in (13, 10, 32):
                if drag["start"] and drag["end"] and drag["start"] != drag["end"]:
                    (ax, ay), (bx, by) = view.to_frame(*drag["start"]), view.to_frame(*drag["end"])
                    answer = ("box", [min(ax, bx), min(ay, by), abs(bx - ax), abs(by - ay)])
                elif proposal:
                    answer = ("proposal",)
                else:
                    continue  # nothing drawn and nothing to accept
            elif key == ord("n"):
                answer = ("hidden",)
            elif key == ord("s"):
                position += 1
                break
            elif key == ord("b"):
                position = max(0, position - 1)
                break
            elif key == ord("q"):
                cv2.destroyAllWindows()
                return
            if answer is not None:
                apply_answer(record, answer, args.proposal_side)
                write_records(path, records)
                position += 1
                break
    cv2.destroyAllWindows()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True, help="dataset folder (labels.jsonl + images), e.g. the recorder's")
    parser.add_argument("--split", default="all", help="label only the records of this split (default: all)")
    parser.add_argument("--status", action="store_true", help="print the counts and exit (no window)")
    parser.add_argument("--proposal-side", type=float, default=0.12,
                        help="side of an accepted proposal's box, x the person box height (default 0.12: the "
                             "generator's median hand is 0.08-0.15 x the box height)")
    parser.add_argument("--window-height", type=int, default=720, help="height of the zoomed view in pixels")
    parser.add_argument("--margin", type=float, default=0.15, help="view margin around the person box, x its longer side")
    args = parser.parse_args(argv)
    if not 0 < args.proposal_side <= 1:
        parser.error(f"--proposal-side must be in (0, 1], got {args.proposal_side}")
    if args.window_height < 100:
        parser.error(f"--window-height must be at least 100, got {args.window_height}")
    if args.margin < 0:
        parser.error(f"--margin must be >= 0, got {args.margin}")
    path = os.path.join(args.data, "labels.jsonl")
    try:
        records = read_records(path)
    except (OSError, ValueError) as err:
        raise SystemExit(str(err))
    for key, value in status(records).items():
        print(f"{key}: {value}")
    if args.status:
        return 0
    todo = [i for i in pending(records) if args.split == "all" or records[i].get("split") == args.split]
    if not todo:
        print("label_hands: nothing to label")
        return 0
    label_interactively(args.data, records, todo, args)
    for key, value in status(records).items():
        print(f"{key}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
