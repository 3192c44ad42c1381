"""training.tools.onset_accuracy: an urgr_eval run's frames sorted by how far the clip's arm was raised."""
import contextlib
import io
import json
import os
import tempfile
import unittest

from training.tools import onset_accuracy


class OnsetAccuracyTest(unittest.TestCase):
    def test_frames_are_counted_by_how_far_the_arm_was_raised(self):
        frames = [("none", 0.0, 1), ("stop", 0.25, 0), ("stop", 0.75, 1), ("stop", 1.0, 1), ("stop", 1.0, 0),
                  ("stop", 0.75, 0), ("none", 0.0, 0)]
        with tempfile.TemporaryDirectory() as tmp:
            clip, run = os.path.join(tmp, "clip"), os.path.join(tmp, "run")
            os.makedirs(clip)
            os.makedirs(run)
            with open(os.path.join(clip, "labels.jsonl"), "w") as f:
                for i, (gesture, onset, _) in enumerate(frames):
                    f.write(json.dumps({"image": f"frames/{i}.jpg", "gesture": gesture, "onset": onset}) + "\n")
            with open(os.path.join(run, "frames.csv"), "w") as f:
                f.write("id,true_gesture,predicted_gesture,correct\n")
                for i, (gesture, _, correct) in enumerate(frames):
                    f.write(f"frames/{i}.jpg,{gesture},none,{correct}\n")
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                self.assertEqual(onset_accuracy.main(["--clip", clip, "--runs", run]), 0)
            line = out.getvalue()
            self.assertIn("all 42.9 % of 7", line)
            self.assertIn("held 50.0 % of 2", line)
            self.assertIn("none 50.0 % of 2", line)
            self.assertIn("rising or falling, < 1/2 0.0 % of 1", line)
            self.assertIn("rising or falling, >= 1/2 50.0 % of 2", line)
            with open(os.path.join(run, "frames.csv"), "a") as f:
                f.write("frames/other.jpg,stop,stop,1\n")
            with self.assertRaises(SystemExit):
                onset_accuracy.main(["--clip", clip, "--runs", run])


if __name__ == "__main__":
    unittest.main()
