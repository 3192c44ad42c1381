#!/usr/bin/python3
"""scripts/make_real_none_clip.py: a video -> a urgr dataset folder of NONE frames at 640x480, every
Nth frame, optionally shrunk onto a canvas of the frame's mean colour; bad input fails with a message.

  /usr/bin/python3 test/real_none_clip_test.py"""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import cv2
import numpy as np

SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts", "make_real_none_clip.py")


def run(*args):
    return subprocess.run([sys.executable, SCRIPT] + [str(a) for a in args], capture_output=True, text=True,
                          timeout=120)


class RealNoneClipTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="urgr_none_clip_")
        cls.video = os.path.join(cls.dir, "walk.avi")
        writer = cv2.VideoWriter(cls.video, cv2.VideoWriter_fourcc(*"MJPG"), 10, (768, 576))
        assert writer.isOpened()
        for k in range(12):  # frame k: grey level 20 k, a white square on the left
            frame = np.full((576, 768, 3), 20 * k, np.uint8)
            frame[200:380, 100:280] = 255
            writer.write(frame)
        writer.release()

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dir, ignore_errors=True)

    def records(self, out):
        with open(os.path.join(out, "labels.jsonl")) as f:
            return [json.loads(line) for line in f]

    def test_every_nth_frame_becomes_a_none_record_at_640x480(self):
        out = os.path.join(self.dir, "full")
        result = run("--video", self.video, "--out", out, "--every", 3)
        self.assertEqual(result.returncode, 0, result.stderr)
        records = self.records(out)
        self.assertEqual(len(records), 4)  # frames 0, 3, 6, 9 of 12
        for k, r in enumerate(records):
            self.assertEqual((r["gesture"], r["person_box"], r["distance_m"], r["frame"]), ("none", None, None, k))
            self.assertIn(f"frame {3 * k},", r["background"])
            image = cv2.imread(os.path.join(out, r["image"]))
            self.assertEqual(image.shape, (480, 640, 3))
            self.assertAlmostEqual(float(image[20, 600].mean()), 60 * k, delta=3)  # the source frame's grey
            self.assertGreater(float(image[240, 158].mean()), 240)  # the square, scaled by 640/768

    def test_a_scale_shrinks_the_frame_onto_its_mean_colour(self):
        out = os.path.join(self.dir, "half")
        result = run("--video", self.video, "--out", out, "--scale", 0.5, "--max-frames", 2)
        self.assertEqual(result.returncode, 0, result.stderr)
        records = self.records(out)
        self.assertEqual(len(records), 2)
        image = cv2.imread(os.path.join(out, records[0]["image"]))
        self.assertEqual(image.shape, (480, 640, 3))
        # Frame 0 is black with the square: the canvas is its mean, the square sits at half size in the centre.
        mean = 255 * (180 * 180) / (768 * 576)
        self.assertAlmostEqual(float(image[10, 10].mean()), mean, delta=3)
        self.assertGreater(float(image[120 + 100, 160 + 80].mean()), 240)  # (100 + 90) x 640/768 / 2 + offset
        self.assertLess(float(image[240, 460].mean()), 10)  # the shrunk frame's own black

    def test_bad_input_fails_with_a_message(self):
        result = run("--video", os.path.join(self.dir, "missing.avi"), "--out", os.path.join(self.dir, "x"))
        self.assertEqual(result.returncode, 1)
        self.assertIn("missing.avi", result.stderr)
        result = run("--video", self.video, "--out", os.path.join(self.dir, "y"), "--scale", 1.5)
        self.assertEqual(result.returncode, 2)
        self.assertIn("--scale", result.stderr)


if __name__ == "__main__":
    unittest.main()
