#!/usr/bin/python3
"""The person-search flags of urgr_image and urgr_eval change what is searched and what is kept, with
the shipped person detector on two frames of the committed demo clip: frame 0 (the user at 4 m, found
in the full frame) and frame 230 (at 20 m: 26 px tall, found only in a zoomed tile).

  /usr/bin/python3 test/detector_flags_test.py BIN_DIR      (BIN_DIR holds urgr_image and urgr_eval)"""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

BIN_DIR = None
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEMO = os.path.join(ROOT, "test", "fixtures", "demo")
NEAR, FAR = "frames/frame_00000.jpg", "frames/frame_00230.jpg"
# The detector alone: these tests are about the person search, and the gesture nets would only slow them.
NO_GESTURES = ["--classifier", ""]


def image_json(*args):
    result = subprocess.run([os.path.join(BIN_DIR, "urgr_image"), *NO_GESTURES, *args], capture_output=True,
                            text=True, timeout=120)
    if result.returncode != 0:
        raise AssertionError(f"urgr_image {' '.join(args)}: exit {result.returncode}: {result.stderr}")
    return [json.loads(line) for line in result.stdout.splitlines()]


class UrgrImageSearchTest(unittest.TestCase):
    def test_a_still_image_is_searched_in_every_tile_by_default(self):
        near, far = image_json(os.path.join(DEMO, NEAR), os.path.join(DEMO, FAR))
        self.assertEqual(len(near["search_regions"]), 10, "the full frame and the 9 tiles of the 3x3 grid")
        self.assertEqual(near["user"], 0)
        self.assertEqual(far["user"], 0, "the 20 m user is found in a zoomed tile")

    def test_fewer_tiles_search_less_and_miss_the_far_user(self):
        (far,) = image_json("--tiles", "0", os.path.join(DEMO, FAR))
        self.assertEqual(len(far["search_regions"]), 1)
        self.assertIsNone(far["user"])
        (two,) = image_json("--tiles", "2", os.path.join(DEMO, NEAR))
        self.assertEqual(len(two["search_regions"]), 3)

    def test_the_score_threshold_decides_which_boxes_are_kept(self):
        (default,) = image_json(os.path.join(DEMO, NEAR))
        score = default["persons"][0]["score"]
        (below,) = image_json("--score-threshold", str(round(score - 0.05, 3)), os.path.join(DEMO, NEAR))
        self.assertEqual(len(below["persons"]), len(default["persons"]))
        (above,) = image_json("--score-threshold", str(round(score + 0.05, 3)), os.path.join(DEMO, NEAR))
        self.assertTrue(all(p["score"] >= score + 0.049 for p in above["persons"]), above["persons"])
        self.assertIsNone(above["user"])

    def test_bad_values_are_refused(self):
        for args in (["--tiles", "10"], ["--score-threshold", "0"], ["--score-threshold", "1.5"]):
            with self.subTest(args=args):
                result = subprocess.run([os.path.join(BIN_DIR, "urgr_image"), *args, os.path.join(DEMO, NEAR)],
                                        capture_output=True, text=True, timeout=60)
                self.assertEqual(result.returncode, 2, result.stderr)
                self.assertIn(args[0], result.stderr.splitlines()[0])


class UrgrEvalScoreThresholdTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="urgr_detector_flags_")
        self.data = os.path.join(self.tmp, "data")
        os.makedirs(os.path.join(self.data, "frames"))
        with open(os.path.join(DEMO, "labels.jsonl")) as labels, \
                open(os.path.join(self.data, "labels.jsonl"), "w") as out:
            for line in labels:
                if json.loads(line)["image"] in (NEAR, FAR):
                    out.write(line)
        for name in (NEAR, FAR):
            shutil.copy(os.path.join(DEMO, name), os.path.join(self.data, name))

    def tearDown(self):
        shutil.rmtree(self.tmp)

    def evaluate(self, *args):
        out = os.path.join(self.tmp, "report")
        result = subprocess.run([os.path.join(BIN_DIR, "urgr_eval"), "--dataset", self.data, "--out", out,
                                 "--no-plots", *NO_GESTURES, "--tiles-untracked", "9", *args],
                                capture_output=True, text=True, timeout=120)
        self.assertEqual(result.returncode, 0, result.stderr)
        with open(os.path.join(out, "report.json")) as f:
            return json.load(f)

    def test_the_threshold_is_applied_and_recorded(self):
        default = self.evaluate()
        self.assertEqual(default["detected"], 2)
        self.assertAlmostEqual(default["run"]["search"]["score_threshold"], 0.35, places=6)
        strict = self.evaluate("--score-threshold", "0.99")
        self.assertEqual(strict["detected"], 0)
        self.assertAlmostEqual(strict["run"]["search"]["score_threshold"], 0.99, places=6)
        loose = self.evaluate("--score-threshold", "0.1")
        # the tracked user's window is never stricter than the search that found them
        self.assertAlmostEqual(loose["run"]["search"]["window_score_threshold"], 0.1, places=6)
        self.assertEqual(loose["detected"], 2)


if __name__ == "__main__":
    BIN_DIR = sys.argv.pop(1)
    unittest.main()
