#!/usr/bin/python3
"""The node's person-search schedule against searching every frame, on a rendered clip whose arms rise
and fall over 0.4 s as a real arm does (training.synth.make_clip --onset 12 --figure 1; 4 m and 12 m, 478 frames),
through urgr_eval with the shipped models: the default schedule (a search every 3rd frame, the pose
following the user between searches) must read the clip about as well as a search on every frame.
Measured when written: every frame 66.5 %, the default 67.2 %.

  /usr/bin/python3 test/onset_schedule_test.py BIN_DIR WORK_DIR   (BIN_DIR holds urgr_eval)"""
import json
import os
import subprocess
import sys
import unittest

BIN_DIR = WORK_DIR = None
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def evaluate(clip, out, *flags):
    subprocess.run([os.path.join(BIN_DIR, "urgr_eval"), "--dataset", clip, "--sequence", "--threads", "2",
                    "--tiles-tracked", "0", "--no-plots", "--out", out, *flags],
                   check=True, capture_output=True, text=True, timeout=900)
    with open(os.path.join(out, "report.json")) as f:
        return json.load(f)


class OnsetScheduleTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.clip = os.path.join(WORK_DIR, "onset_clip")
        if not os.path.exists(os.path.join(cls.clip, "labels.jsonl")):
            subprocess.run(["/usr/bin/python3", "-m", "training.synth.make_clip", "--out", cls.clip, "--seed", "7",
                            "--distances", "4", "12", "--hold", "31", "--pause", "14", "--onset", "12",
                            "--figure", "1"],
                           check=True, cwd=ROOT, capture_output=True, text=True, timeout=900,
                           env=dict(os.environ, PYTHONPATH=ROOT))
        cls.every_frame = evaluate(cls.clip, os.path.join(WORK_DIR, "every_frame"))
        cls.default = evaluate(cls.clip, os.path.join(WORK_DIR, "default"), "--detect-every", "3")
        print("onset clip: every frame %.1f %% (detection %.1f %%), default schedule %.1f %% (detection %.1f %%)" % (
            100 * cls.every_frame["accuracy"], 100 * cls.every_frame["detection_rate"],
            100 * cls.default["accuracy"], 100 * cls.default["detection_rate"]))

    def test_the_clip_is_read(self):
        self.assertEqual(self.every_frame["frames"]["processed"], 478)
        self.assertEqual(self.default["frames"]["processed"], 478)
        self.assertGreaterEqual(self.every_frame["accuracy"], 0.55, "the shipped models read the near user's gestures")
        self.assertGreaterEqual(self.default["detection_rate"], 0.70)

    def test_the_default_schedule_reads_it_about_as_well_as_every_frame(self):
        self.assertGreaterEqual(self.default["accuracy"], self.every_frame["accuracy"] - 0.02)


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    BIN_DIR, WORK_DIR = sys.argv.pop(1), sys.argv.pop(1)
    os.makedirs(WORK_DIR, exist_ok=True)
    unittest.main()
