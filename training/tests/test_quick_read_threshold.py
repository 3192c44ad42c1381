"""training.tools.quick_read_threshold: the quick read worked out from two probability files."""
import json
import os
import tempfile
import unittest

import numpy as np

from training.tools import quick_read_threshold as tool
from training.urgr_train.gestures import GESTURES


def one_hot_like(classes, confidences):
    """Rows whose top class is classes[i] with probability confidences[i], the rest spread evenly."""
    p = np.zeros((len(classes), len(GESTURES)), dtype=np.float32)
    for i, (c, q) in enumerate(zip(classes, confidences)):
        p[i, :] = (1 - q) / (len(GESTURES) - 1)
        p[i, c] = q
    return p


class QuickReadThresholdTest(unittest.TestCase):
    def setUp(self):
        # truth: none, pointing, stop, stop; the quick pair is sure and wrong on record 1, unsure and
        # wrong on record 2, unsure and right on 3; the full pair is right on 1-3 and reads record 0 wrong.
        self.truth = np.array([0, 1, 4, 4])
        self.quick = one_hot_like([0, 2, 3, 4], [0.99, 0.95, 0.5, 0.6])
        self.full = one_hot_like([5, 1, 4, 4], [0.85, 0.9, 0.7, 0.9])

    def test_the_threshold_decides_who_answers(self):
        low, mid, high = tool.table(self.truth, self.quick, self.full, [0.0, 0.9, 1.01])
        self.assertEqual(low["passed_on"], 0.0)  # the quick pair alone: records 0 and 3 right
        self.assertEqual(low["accuracy"], 0.5)
        self.assertEqual(high["passed_on"], 1.0)  # the full pair alone: records 1-3 right
        self.assertEqual(high["accuracy"], 0.75)
        self.assertEqual(high["against_full"], 0)
        self.assertEqual(high["none_as_gesture"], 1)  # record 0, at 0.85: acted on
        self.assertEqual(high["none_as_gesture_acted"], 1)
        # 0.9: the quick pair keeps records 0 (right) and 1 (wrong); the full pair reads 2 and 3.
        self.assertEqual(mid["passed_on"], 0.5)
        self.assertEqual(mid["accuracy"], 0.75)
        self.assertEqual(mid["against_full"], 0)
        self.assertEqual(mid["none_as_gesture"], 0)
        predictions, confidences, passed_on = tool.quick_read(self.quick, self.full, 0.9)
        np.testing.assert_array_equal(predictions, [0, 2, 4, 4])
        np.testing.assert_array_equal(passed_on, [False, False, True, True])
        np.testing.assert_allclose(confidences, [0.99, 0.95, 0.7, 0.9], rtol=1e-6)

    def test_the_chosen_threshold_is_the_lowest_that_keeps_the_full_pairs_accuracy(self):
        rows = tool.table(self.truth, self.quick, self.full, [0.0, 0.5, 0.9, 0.95])
        self.assertEqual([r["against_full"] for r in rows], [-1, -1, 0, 0])
        self.assertEqual(tool.chosen_threshold(rows), 0.9)
        self.assertEqual(tool.chosen_threshold(rows[:2]), 1.0)  # none keeps it: every frame passed on

    def test_main_reads_the_split_and_refuses_files_of_another_shape(self):
        with tempfile.TemporaryDirectory() as d:
            with open(os.path.join(d, "labels.jsonl"), "w") as f:
                for i, g in enumerate(self.truth):
                    f.write(json.dumps({"split": "val", "gesture": GESTURES[g], "image": f"{i}.jpg"}) + "\n")
                f.write(json.dumps({"split": "test", "gesture": "none", "image": "t.jpg"}) + "\n")
            np.save(os.path.join(d, "q.npy"), self.quick)
            np.save(os.path.join(d, "f.npy"), self.full)
            out = os.path.join(d, "out.json")
            tool.main(["--data", d, "--split", "val", "--quick", os.path.join(d, "q.npy"), "--full",
                       os.path.join(d, "f.npy"), "--thresholds", "0.9", "--out-json", out])
            with open(out) as f:
                result = json.load(f)
            self.assertEqual(result["records"], 4)
            self.assertEqual(result["rows"][0]["accuracy"], 0.75)
            self.assertEqual(result["chosen"], 0.9)
            # --write-manifest: the chosen threshold lands in the block, the rest of the manifest stays.
            manifest = os.path.join(d, "recognizer.json")
            with open(manifest, "w") as f:
                json.dump({"format": "urgr-recognizer-manifest", "hand_quick_read": {"min_confidence": 0.5}}, f)
            tool.main(["--data", d, "--split", "val", "--quick", os.path.join(d, "q.npy"), "--full",
                       os.path.join(d, "f.npy"), "--thresholds", "0.5", "0.9", "0.95", "--write-manifest", manifest])
            with open(manifest) as f:
                written = json.load(f)
            self.assertEqual(written, {"format": "urgr-recognizer-manifest", "hand_quick_read": {"min_confidence": 0.9}})
            with open(manifest, "w") as f:
                json.dump({"format": "urgr-recognizer-manifest"}, f)
            with self.assertRaises(SystemExit) as no_block:
                tool.main(["--data", d, "--split", "val", "--quick", os.path.join(d, "q.npy"), "--full",
                           os.path.join(d, "f.npy"), "--write-manifest", manifest])
            self.assertIn("no hand_quick_read block", str(no_block.exception))
            np.save(os.path.join(d, "short.npy"), self.full[:3])
            with self.assertRaises(SystemExit) as caught:
                tool.main(["--data", d, "--quick", os.path.join(d, "q.npy"), "--full", os.path.join(d, "short.npy")])
            self.assertIn("--full has shape", str(caught.exception))


if __name__ == "__main__":
    unittest.main()
