"""evaluate.py's report: every sample lands in exactly its distance bin, arm, edge cases and background
kind, and the selective rows count what could move the robot."""
import os
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
from training import evaluate


def record(arm, kind, edge_cases=(), background=None):
    return {"arm": arm, "background_kind": kind, "edge_cases": list(edge_cases),
            "background": background or f"procedural/{kind}/1"}


class BreakdownTest(unittest.TestCase):
    def setUp(self):
        self.records = [record("left", "photo", background="plasma/Path"), record("right", "room", ["gloves"]),
                        record("left", "photo", ["gloves", "sitting"], "opencv/leuvenA"), record(None, "outdoor"),
                        record("right", "photo", background="plasma/Path")]
        # (true, predicted, distance, record index, enhanced)
        self.rows = [(1, 1, 3.0, 0, False), (2, 3, 22.0, 1, True), (0, 0, 24.9, 2, True), (0, 4, 27.0, 3, True),
                     (5, 4, 7.0, 4, False)]

    def test_each_sample_counts_in_its_groups_only(self):
        b = evaluate.breakdown(self.rows, self.records, [0.9, 0.95, 0.6, 0.85, 0.5])
        self.assertEqual(b["count"], 5)
        self.assertAlmostEqual(b["accuracy"], 0.4)
        self.assertEqual(b["per_distance_bin"]["2-5"]["count"], 1)
        self.assertEqual(b["per_distance_bin"]["20-25"], {"count": 2, "accuracy": 0.5,
                                                         "confusion": b["per_distance_bin"]["20-25"]["confusion"]})
        self.assertEqual(b["per_distance_bin"]["20-25"]["confusion"][2][3], 1)
        self.assertIsNone(b["per_distance_bin"]["10-15"]["accuracy"])
        self.assertEqual(b["per_distance_bin"]["5-10"]["count"], 1)
        self.assertEqual(b["per_arm"], {"left": {"count": 2, "accuracy": 1.0}, "right": {"count": 2, "accuracy": 0.0}})
        self.assertEqual(b["per_edge_case"]["gloves"], {"count": 2, "accuracy": 0.5})
        self.assertEqual(b["per_edge_case"]["sitting"], {"count": 1, "accuracy": 1.0})
        self.assertEqual(b["per_background_kind"], {"outdoor": {"count": 1, "accuracy": 0.0},
                                                    "photo": {"count": 3, "accuracy": 2 / 3},
                                                    "room": {"count": 1, "accuracy": 0.0}})
        # Photos one by one (procedural backdrops have a row of their kind only).
        self.assertEqual(b["per_photo"], {"opencv/leuvenA": {"count": 1, "accuracy": 1.0},
                                          "plasma/Path": {"count": 2, "accuracy": 0.5}})

    def test_gesture_samples_count_by_how_much_of_their_hand_shows(self):
        records = [dict(r) for r in self.records]
        for r, share in zip(records, (1.0, 0.2, None, None, 0.5)):  # NONE and older records have none
            r["hand_visible"] = share
        del records[2]["hand_visible"]
        b = evaluate.breakdown(self.rows, records, [0.9] * 5)
        self.assertEqual(b["per_hand_visibility"], {"visible (>= 0.5)": {"count": 2, "accuracy": 0.5},
                                                    "hidden (< 0.5)": {"count": 1, "accuracy": 0.0}})
        c = {"model": "m", "sr_model": "none", "enhanced_fraction": 0.0, **b}
        self.assertIn("| gesturing hand hidden (< 0.5) | 1 | 0.0% |", evaluate.markdown({"classification": c}))
        self.assertEqual(evaluate.breakdown(self.rows, self.records, [0.9] * 5)["per_hand_visibility"], {})

    def test_gesture_samples_count_by_their_arm_placement(self):
        records = [dict(r) for r in self.records]
        for r, placement in zip(records, ("default", "raised", "raised", None, "default")):  # NONE: null
            r["arm_placement"] = placement
        del records[4]["arm_placement"]  # figure 1 records have no placement
        b = evaluate.breakdown(self.rows, records, [0.9] * 5)
        self.assertEqual(b["per_arm_placement"], {"default": {"count": 1, "accuracy": 1.0},
                                                  "raised": {"count": 2, "accuracy": 0.5}})
        c = {"model": "m", "sr_model": "none", "enhanced_fraction": 0.0, **b}
        self.assertIn("| arm placement: raised | 2 | 50.0% |", evaluate.markdown({"classification": c}))
        self.assertEqual(evaluate.breakdown(self.rows, self.records, [0.9] * 5)["per_arm_placement"], {})

    def test_an_output_in_a_missing_folder_is_refused_before_evaluating(self):
        import contextlib
        import io
        for flag in ("--out-json", "--out-md", "--out-records", "--out-probabilities"):
            err = io.StringIO()
            with self.assertRaises(SystemExit), contextlib.redirect_stderr(err):
                evaluate.parse_args(["--data", "d", "--hand-locator", "l.pt", "--hand-classifier", "c.pt",
                                     flag, "/no/such/folder/out"])
            self.assertIn("/no/such/folder", err.getvalue())

    def test_probabilities_are_written_in_record_order_and_every_record_is_needed(self):
        import os
        import tempfile

        import numpy as np
        rows = [(0, 0, 3.0, 2, False), (1, 1, 8.0, 0, False), (2, 2, 12.0, 1, False)]  # loader order != record order
        probabilities = [[0.9] + [0.02] * 5, [0.1, 0.5] + [0.1] * 4, [0.2, 0.2, 0.6, 0.0, 0.0, 0.0]]
        with tempfile.TemporaryDirectory() as folder:
            path = os.path.join(folder, "p.npy")
            evaluate.write_probabilities(path, rows, probabilities, 3)
            table = np.load(path)
            self.assertEqual(table.shape, (3, 6))
            np.testing.assert_allclose(table[2], probabilities[0], rtol=1e-6)
            np.testing.assert_allclose(table[0], probabilities[1], rtol=1e-6)
            np.testing.assert_allclose(table[1], probabilities[2], rtol=1e-6)
            with self.assertRaisesRegex(RuntimeError, "1 records were not evaluated"):
                evaluate.write_probabilities(path, rows[:2], probabilities[:2], 3)

    def test_selective_rows_count_none_read_as_a_gesture(self):
        b = evaluate.breakdown(self.rows[:4], self.records, [0.9, 0.95, 0.6, 0.85])
        at_08 = b["selective"]["0.8"]
        self.assertAlmostEqual(at_08["coverage"], 0.75)  # 0.6 drops out
        self.assertAlmostEqual(at_08["accuracy"], 1 / 3)
        self.assertAlmostEqual(at_08["none_read_as_gesture"], 0.5)  # of the two NONE samples, one read as stop at 0.85
        self.assertEqual(b["selective"]["0.9"]["none_read_as_gesture"], 0.0)

    def test_the_report_has_a_row_per_background_kind(self):
        b = evaluate.breakdown(self.rows, self.records, [0.9, 0.95, 0.6, 0.85, 0.5])
        c = {"model": "m", "sr_model": "none", "enhanced_fraction": 0.0, **b}
        report = evaluate.markdown({"classification": c})
        self.assertIn("| background: photo | 3 | 66.7% |", report)
        self.assertIn("| photo: plasma/Path | 2 | 50.0% |", report)
        self.assertIn("| 20-25 | 2 | 50.0% |", report)


if __name__ == "__main__":
    unittest.main()
