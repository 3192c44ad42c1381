"""label_hands.py: which records it asks about, what each answer writes, that the file is replaced
whole with every other key kept, and that training reads the result (the hand centre it trains on)."""
import contextlib
import io
import json
import os
import shutil
import tempfile
import unittest
from types import SimpleNamespace
from unittest import mock

HERE = os.path.dirname(os.path.abspath(__file__))
from training import label_hands
from training.urgr_train.dataset import read_labels
from training.urgr_train.hand_dataset import hand_centre


def recorded(image, gesture, proposal=True, **extra):
    record = {"image": image, "gesture": gesture, "distance_m": 12.0, "person_box": [100, 50, 40, 200],
              "arm": "left", "source": "recorder", "stamp": 3.5, "operator": "lab"}
    if proposal:
        record["hand_proposal"] = {"centre": [130.0, 110.0], "region": [85, 65, 90, 90], "confidence": 0.4}
    record.update(extra)
    return record


class LabelHandsTest(unittest.TestCase):
    def setUp(self):
        self.folder = tempfile.mkdtemp(prefix="urgr_label_hands_")
        self.path = os.path.join(self.folder, "labels.jsonl")
        self.records = [
            recorded("a.png", "thumbs_up"),
            recorded("b.png", "none"),
            recorded("c.png", "stop", proposal=False),
            recorded("d.png", "pointing", hand_box=[1, 2, 3, 4]),
            recorded("e.png", "beckoning", hand_box=None),
        ]
        with open(self.path, "w") as f:
            for r in self.records:
                f.write(json.dumps(r) + "\n\n")  # blank lines are dropped, not records

    def tearDown(self):
        shutil.rmtree(self.folder, ignore_errors=True)

    def test_asks_only_about_gesture_records_without_an_answer(self):
        records = label_hands.read_records(self.path)
        self.assertEqual(len(records), 5)
        # none has no hand; d has a box; e's null is the answer "not visible"
        self.assertEqual(label_hands.pending(records), [0, 2])

    def test_each_answer_writes_its_box_and_where_it_came_from(self):
        records = label_hands.read_records(self.path)
        a = label_hands.apply_answer(dict(records[0]), ("proposal",), 0.12)
        side = 0.12 * 200
        self.assertEqual(a["hand_box"], [130 - side / 2, 110 - side / 2, side, side])
        self.assertEqual(a["hand_box_by"], "labeller accepted hand_proposal")
        drawn = label_hands.apply_answer(dict(records[0]), ("box", [120, 100, 10, 14]), 0.12)
        self.assertEqual((drawn["hand_box"], drawn["hand_box_by"]), ([120.0, 100.0, 10.0, 14.0], "labeller"))
        hidden = label_hands.apply_answer(dict(records[0]), ("hidden",), 0.12)
        self.assertIsNone(hidden["hand_box"])
        with self.assertRaisesRegex(ValueError, "c.png has no hand_proposal"):
            label_hands.apply_answer(dict(records[2]), ("proposal",), 0.12)
        with self.assertRaisesRegex(ValueError, "w, h > 0"):
            label_hands.apply_answer(dict(records[0]), ("box", [120, 100, 0, 14]), 0.12)
        with self.assertRaisesRegex(ValueError, "unknown answer"):
            label_hands.apply_answer(dict(records[0]), ("maybe",), 0.12)

    def test_the_file_is_replaced_whole_and_training_reads_the_centre(self):
        records = label_hands.read_records(self.path)
        label_hands.apply_answer(records[0], ("proposal",), 0.12)
        label_hands.write_records(self.path, records)
        label_hands.apply_answer(records[2], ("box", [120, 100, 10, 14]), 0.12)
        label_hands.write_records(self.path, records)
        again = label_hands.read_records(self.path)
        self.assertEqual(label_hands.pending(again), [])
        self.assertEqual(again[0]["operator"], "lab", "other keys are kept")
        self.assertEqual(again[0]["hand_proposal"], self.records[0]["hand_proposal"])
        self.assertFalse(os.path.exists(self.path + ".tmp"))
        with open(self.path + ".orig") as f:
            original = [json.loads(line) for line in f if line.strip()]
        self.assertEqual(original, self.records, ".orig is the file before the first answer, not after the second")
        trained = read_labels(self.folder)
        self.assertEqual(hand_centre(trained[0]), (130.0, 110.0), "the accepted proposal's centre is the locator's")
        self.assertEqual(hand_centre(trained[2]), (125.0, 107.0))
        self.assertIsNone(hand_centre(trained[4]), "a hidden hand gives the locator no target")

    def test_status_counts(self):
        counts = label_hands.status(label_hands.read_records(self.path))
        self.assertEqual(counts["gesture records"], 4)
        self.assertEqual(counts["hand_box labelled"], 1)
        self.assertEqual(counts["hand not visible"], 1)
        self.assertEqual(counts["still to label"], 2)
        self.assertEqual(counts["still to label, with a proposal"], 1)
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            self.assertEqual(label_hands.main(["--data", self.folder, "--status"]), 0)
        self.assertIn("still to label: 2", out.getvalue())

    def test_bad_input_is_a_clear_error(self):
        with open(self.path, "a") as f:
            f.write("{not json\n")
        with self.assertRaisesRegex(ValueError, r"labels.jsonl:11: not JSON"):
            label_hands.read_records(self.path)
        with self.assertRaisesRegex(FileNotFoundError, "no labels file"):
            label_hands.read_records(os.path.join(self.folder, "missing.jsonl"))
        with contextlib.redirect_stderr(io.StringIO()) as err, self.assertRaises(SystemExit):
            label_hands.main(["--data", self.folder, "--status", "--proposal-side", "0"])
        self.assertIn("--proposal-side must be in (0, 1]", err.getvalue())

    def test_the_zoomed_view_maps_back_to_frame_pixels(self):
        view = label_hands.View((480, 640, 3), [300, 200, 20, 60], 720, 0.15)
        for point in [(300, 200), (310.5, 233.25), (320, 260)]:
            u, v = view.to_window(*point)
            x, y = view.to_frame(u, v)
            self.assertAlmostEqual(x, point[0], delta=0.5 / view.scale + 1e-9)
            self.assertAlmostEqual(y, point[1], delta=0.5 / view.scale + 1e-9)
        self.assertGreater(view.scale, 5, "a 60-px person fills the 720-px view")

    def test_the_window_loop_writes_what_the_labeller_did(self):
        # The GUI with cv2's window calls replaced by a scripted labeller: a drag and Enter on the
        # first record; on the second, Enter with nothing drawn and no proposal to accept (ignored),
        # then n (not visible).
        import cv2
        import numpy as np
        for name in ("a.png", "c.png"):
            cv2.imwrite(os.path.join(self.folder, name), np.full((480, 640, 3), 90, np.uint8))
        callback = {}
        view = label_hands.View((480, 640, 3), [100, 50, 40, 200], 720, 0.15)
        start, end = view.to_window(120, 100), view.to_window(132, 114)

        def drag():
            callback["f"](cv2.EVENT_LBUTTONDOWN, *start, 0, None)
            callback["f"](cv2.EVENT_MOUSEMOVE, *end, cv2.EVENT_FLAG_LBUTTON, None)
            callback["f"](cv2.EVENT_LBUTTONUP, *end, 0, None)
            return -1

        script = iter([drag, 13, 13, ord("n")])

        def wait_key(delay):
            step = next(script)
            return step() if callable(step) else step

        args = SimpleNamespace(window_height=720, margin=0.15, proposal_side=0.12)
        records = label_hands.read_records(self.path)
        with mock.patch.object(cv2, "namedWindow"), mock.patch.object(cv2, "imshow"), \
                mock.patch.object(cv2, "destroyAllWindows"), mock.patch.object(cv2, "waitKey", wait_key), \
                mock.patch.object(cv2, "setMouseCallback", lambda w, f: callback.update(f=f)):
            label_hands.label_interactively(self.folder, records, label_hands.pending(records), args)
        saved = label_hands.read_records(self.path)
        box = saved[0]["hand_box"]
        for got, want in zip(box, [120, 100, 12, 14]):
            self.assertAlmostEqual(got, want, delta=1.0 / view.scale + 1e-6)
        self.assertEqual(saved[0]["hand_box_by"], "labeller")
        self.assertIsNone(saved[2]["hand_box"], "n: not visible")
        self.assertEqual(label_hands.pending(saved), [])


if __name__ == "__main__":
    unittest.main()
