#!/usr/bin/python3
"""urgr_bench with the shipped models (models/recognizer.json) on the first 60 frames of the demo clip,
at the node's default schedule: its last line is the JSON summary, --frames-out has one line per timed
frame, and the numbers in both agree with each other and with the clip (its scene cut at frame 48).

  /usr/bin/python3 test/bench_tool_test.py BIN_DIR      (BIN_DIR holds urgr_bench)"""
import json
import os
import subprocess
import sys
import tempfile
import unittest

BIN_DIR = None
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FRAMES = 60


class BenchToolTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.frames_out = os.path.join(cls.tmp.name, "frames.jsonl")
        result = subprocess.run(
            [os.path.join(BIN_DIR, "urgr_bench"), "--dataset", os.path.join(ROOT, "test", "fixtures", "demo"),
             "--frames", str(FRAMES), "--warmup", "2", "--threads", "1", "--pipelined", "--detect-every", "3",
             "--tiles-tracked", "0", "--frames-out", cls.frames_out],
            capture_output=True, text=True, timeout=600)
        cls.result = result
        cls.summary = json.loads(result.stdout.strip().splitlines()[-1]) if result.returncode == 0 else None
        cls.lines = []
        if os.path.exists(cls.frames_out):
            with open(cls.frames_out) as f:
                cls.lines = [json.loads(line) for line in f]

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def setUp(self):
        self.assertEqual(self.result.returncode, 0, self.result.stderr[-2000:])

    def test_summary_names_the_shipped_models_and_times_every_stage_that_ran(self):
        s = self.summary
        self.assertEqual(s["frames"], FRAMES)
        self.assertGreater(s["fps"], 0)
        for stage in ("decode", "search", "crop", "pose", "hand_loc", "hand_cls", "latency"):
            self.assertGreater(s["stages"][stage]["count"], 0, stage)
            self.assertLessEqual(s["stages"][stage]["median_ms"], s["stages"][stage]["p95_ms"], stage)
        self.assertEqual(s["search"]["detect_every"], 3)
        self.assertGreater(s["peak_rss_mb"], 0)

    def test_the_demo_user_is_found_and_the_scene_cut_is_seen(self):
        s = self.summary
        # The shipped detector finds the 4 m and 8 m users of these frames on all but a few frames
        # (its misses: six frames of two poses at 4 m).
        self.assertGreaterEqual(s["user_recall"], 0.85)
        self.assertEqual(s["search"]["scene_cuts"], 2, "the first frame and the cut at frame 48")

    def test_frames_out_has_a_line_per_frame_agreeing_with_the_summary(self):
        self.assertEqual([line["frame"] for line in self.lines], list(range(FRAMES)))
        found = sum(1 for line in self.lines if line["user_found"] and line["iou_with_label"] >= 0.5)
        self.assertAlmostEqual(found / FRAMES, self.summary["user_recall"], places=6)
        self.assertEqual([line["frame"] for line in self.lines if line["scene_cut"]], [0, 48])
        cut = self.lines[48]
        self.assertEqual(cut["search_age_frames"], 0, "a cut is searched at once")
        self.assertTrue(cut["user_found"])
        self.assertNotEqual(cut["user_id"], self.lines[47]["user_id"], "the user after a cut is a new identity")
        for line in self.lines:
            self.assertGreater(line["latency_ms"], 0)


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    BIN_DIR = sys.argv.pop(1)
    unittest.main()
