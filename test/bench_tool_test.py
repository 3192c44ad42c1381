#!/usr/bin/python3
"""urgr_bench with the shipped models (models/recognizer.json) on the first 60 frames of the demo clip,
at the node's default schedule: its last line is the JSON summary, --frames-out has one line per timed
frame, and the numbers in both agree with each other and with the clip (its scene cut at frame 48);
--camera-rate drops the frames a busy recognizer cannot take, and only those.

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


def run_bench(*flags, frames):
    """urgr_bench on the demo clip at the node's default schedule: (completed process, summary, frame lines)."""
    with tempfile.TemporaryDirectory() as tmp:
        frames_out = os.path.join(tmp, "frames.jsonl")
        result = subprocess.run(
            [os.path.join(BIN_DIR, "urgr_bench"), "--dataset", os.path.join(ROOT, "test", "fixtures", "demo"),
             "--frames", str(frames), "--warmup", "2", "--threads", "1", "--pipelined", "--detect-every", "3",
             "--tiles-tracked", "0", "--frames-out", frames_out, *flags],
            capture_output=True, text=True, timeout=600)
        if result.returncode != 0:
            return result, None, []
        with open(frames_out) as f:
            lines = [json.loads(line) for line in f]
    return result, json.loads(result.stdout.strip().splitlines()[-1]), lines


class BenchToolTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.result, cls.summary, cls.lines = run_bench(frames=FRAMES)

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


class CameraRateTest(unittest.TestCase):
    """--camera-rate: frames arrive at a camera's pace into a queue of one, as urgr_node takes them."""

    def test_a_camera_faster_than_the_recognizer_has_its_late_frames_dropped_not_delayed(self):
        arrived = 40
        result, s, lines = run_bench("--camera-rate", "200", frames=arrived)
        self.assertEqual(result.returncode, 0, result.stderr[-2000:])
        camera = s["camera"]
        self.assertEqual((camera["rate_hz"], camera["frames_arrived"]), (200, arrived))
        self.assertGreater(camera["frames_dropped"], 0, "a frame every 5 ms outpaces the recognizer")
        self.assertEqual(s["frames_delivered"] + camera["frames_dropped"], arrived)
        delivered = [line["frame"] for line in lines]
        self.assertEqual(len(delivered), s["frames_delivered"])
        self.assertEqual(delivered[0], 0)
        self.assertEqual(delivered, sorted(set(delivered)), "each frame once, in arrival order")
        self.assertEqual(s["stages"]["latency"]["count"], s["frames_delivered"])
        # A dropped frame is skipped, not queued: the newest arrived frame is the one taken, so the run
        # lasts about as long as the camera takes to deliver the frames, and no frame waits long.
        self.assertLessEqual(s["fps"], 200 * 1.05)
        self.assertGreater(len(set(delivered) & set(range(arrived - 5, arrived))), 0, "the clip's last frames are read")

    def test_a_camera_slower_than_the_recognizer_loses_no_frame(self):
        arrived = 6
        result, s, lines = run_bench("--camera-rate", "2", frames=arrived)
        self.assertEqual(result.returncode, 0, result.stderr[-2000:])
        self.assertEqual(s["camera"]["frames_dropped"], 0, "a frame every 500 ms")
        self.assertEqual([line["frame"] for line in lines], list(range(arrived)))
        # The last frame arrives (arrived - 1) / 2 s after the first: no faster than the camera.
        self.assertLessEqual(s["fps"], arrived / ((arrived - 1) / 2), "frames are handed over at the camera's pace")

    def test_a_bad_camera_rate_is_refused(self):
        for rate in ("0", "-5", "abc"):
            result = subprocess.run([os.path.join(BIN_DIR, "urgr_bench"), "--camera-rate", rate],
                                    capture_output=True, text=True, timeout=60)
            self.assertEqual(result.returncode, 2, rate)
            self.assertIn("--camera-rate", result.stderr, rate)


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    BIN_DIR = sys.argv.pop(1)
    unittest.main()
