"""compare_evaluations: one column per report, rows in the report's bin order, a measure a report lacks
shown as '-', counts only where the columns' samples differ, and a file that is not a report refused."""
import contextlib
import io
import json
import os
import tempfile
import unittest

from training.tools import compare_evaluations as compare


def report(accuracy, bins, placements=None, count=100, none_rate=0.02):
    block = {"accuracy": accuracy, "count": count, "hand_hit_rate": 0.7,
             "per_distance_bin": {name: {"accuracy": a, "count": n} for name, (a, n) in bins.items()},
             "selective": {"0.5": {"coverage": 0.8, "accuracy": 0.9, "none_read_as_gesture": none_rate}}}
    if placements is not None:
        block["per_arm_placement"] = {name: {"accuracy": a, "count": n} for name, (a, n) in placements.items()}
    return {"data": "D", "split": "test", "classification": block}


class CompareEvaluationsTest(unittest.TestCase):
    def test_rows_keep_the_bin_order_and_mark_what_a_report_lacks(self):
        one = report(0.8, {"2-5": (0.9, 10), "20-25": (0.6, 20)})
        two = report(0.7, {"2-5": (0.85, 10), "20-25": (0.65, 20)}, placements={"raised": (0.5, 4), "default": (0.75, 30)})
        rows = dict(compare.comparison_rows([("a", one), ("b", two)],
                                            ["overall", "bins", "placements", "hand", "none"]))
        labels = [label for label, _ in compare.comparison_rows([("a", one), ("b", two)], ["bins", "placements"])]
        self.assertEqual(labels, ["2-5", "20-25", "arm placement: default", "arm placement: raised"])
        self.assertEqual(rows["overall"], [(0.8, 100), (0.7, 100)])
        self.assertEqual(rows["20-25"], [(0.6, 20), (0.65, 20)])
        self.assertEqual(rows["arm placement: raised"], [(None, None), (0.5, 4)])
        self.assertEqual(rows["NONE read as a gesture, confidence >= 0.5"], [(0.02, None), (0.02, None)])

    def test_the_table_shows_counts_only_where_they_differ(self):
        one = report(0.8, {"2-5": (0.9, 10)}, count=100)
        two = report(0.5, {"2-5": (0.25, 12)}, count=100)
        with tempfile.TemporaryDirectory() as tmp:
            paths = []
            for name, r in (("one", one), ("two", two)):
                paths.append(os.path.join(tmp, name + ".json"))
                with open(paths[-1], "w") as f:
                    json.dump(r, f)
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                compare.main(["old=" + paths[0], "new=" + paths[1], "--markdown", "--rows", "overall,bins"])
        lines = out.getvalue().splitlines()
        self.assertEqual(lines[0], "| rows | old | new |")
        self.assertIn("| overall | 80.0 % | 50.0 % |", lines)
        self.assertIn("| 2-5 | 90.0 % (10) | 25.0 % (12) |", lines)

    def test_what_is_not_a_report_is_refused(self):
        with self.assertRaisesRegex(ValueError, "not a training.evaluate report"):
            compare.comparison_rows([("x", {"data": "D"})])
        with self.assertRaisesRegex(ValueError, "unknown row group"):
            compare.comparison_rows([("a", report(0.5, {}))], ["nonsense"])
        with contextlib.redirect_stderr(io.StringIO()), self.assertRaises(SystemExit):
            compare.main(["no-equals-sign.json"])


if __name__ == "__main__":
    unittest.main()
