#!/usr/bin/python3
"""Every urgr command-line tool refuses a bad flag or value with exit status 2 and one line naming the
tool, the flag and the value, and never aborts (std::stoi on `--frames abc` used to end a tool with
"terminate called ..." and SIGABRT).

  /usr/bin/python3 test/tools_cli_test.py BIN_DIR      (BIN_DIR holds the tools)"""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

BIN_DIR = None

# tool -> (a flag taking a number, a value out of its range); each tool must also refuse garbage,
# a missing value and an unknown flag.
NUMERIC_FLAG = {
    "urgr_image": ("--hfov-deg", "500"),
    "urgr_detector_eval": ("--frames", "2"),
    "urgr_dataset_bag": ("--rate", "-1"),
    "urgr_eval": ("--threads", "65"),
}


def run(tool, *args):
    result = subprocess.run([os.path.join(BIN_DIR, tool), *args], capture_output=True, text=True, timeout=60)
    return result.returncode, result.stderr


class ToolCommandLineTest(unittest.TestCase):
    def check_refused(self, tool, args, *words):
        rc, err = run(tool, *args)
        self.assertEqual(rc, 2, f"{tool} {' '.join(args)}: exit {rc}, stderr: {err}")
        first = err.splitlines()[0] if err else ""
        self.assertTrue(first.startswith(tool + ": "), f"{tool}: first stderr line {first!r}")
        for word in words:
            self.assertIn(word, first, f"{tool} {' '.join(args)}: {first!r} does not name {word!r}")
        self.assertNotIn("terminate called", err)

    def test_garbage_number_is_refused_with_the_flag_named(self):
        for tool, (flag, _) in NUMERIC_FLAG.items():
            with self.subTest(tool=tool):
                self.check_refused(tool, [flag, "12abc"], flag, "12abc")

    def test_number_out_of_range_is_refused(self):
        for tool, (flag, bad) in NUMERIC_FLAG.items():
            with self.subTest(tool=tool):
                self.check_refused(tool, [flag, bad], flag, bad)

    def test_missing_value_is_refused(self):
        for tool, (flag, _) in NUMERIC_FLAG.items():
            with self.subTest(tool=tool):
                self.check_refused(tool, [flag], flag, "needs a value")

    def test_unknown_flag_is_refused(self):
        for tool in NUMERIC_FLAG:
            with self.subTest(tool=tool):
                self.check_refused(tool, ["--no-such-flag"], "unknown option", "--no-such-flag")

    def test_a_bad_mirror_read_is_refused(self):
        for tool in ("urgr_image", "urgr_eval", "urgr_bench"):
            with self.subTest(tool=tool):
                self.check_refused(tool, ["--hand-mirror-read", "sideways"], "--hand-mirror-read", "sideways")

    def test_a_bad_user_policy_is_refused(self):
        for tool in ("urgr_image", "urgr_eval", "urgr_bench"):
            with self.subTest(tool=tool):
                self.check_refused(tool, ["--user-policy", "closest"], "--user-policy", "closest", "gesturing")

    def test_help_exits_zero(self):
        for tool in NUMERIC_FLAG:
            with self.subTest(tool=tool):
                result = subprocess.run([os.path.join(BIN_DIR, tool), "--help"], capture_output=True, text=True,
                                        timeout=60)
                self.assertEqual(result.returncode, 0, result.stderr)
                self.assertIn("usage", result.stdout.lower())


ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODELS = os.path.join(ROOT, "models")
DEMO_FRAME = os.path.join(ROOT, "test", "fixtures", "demo", "frames", "frame_00006.jpg")


class UrgrImageInputTest(unittest.TestCase):
    """urgr_image on the models that ship: bad images and a corrupted model are errors (exit 1) that
    name the file; unknown values are null."""

    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="urgr_image_test_")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def image(self, *args):
        result = subprocess.run([os.path.join(BIN_DIR, "urgr_image"), *args], capture_output=True, text=True,
                                timeout=120)
        return result.returncode, result.stdout, result.stderr

    def test_a_directory_is_not_a_regular_file(self):
        rc, _, err = self.image(self.tmp)
        self.assertEqual(rc, 1, err)
        self.assertIn("not a regular file", err)

    def test_a_truncated_jpeg_is_an_error(self):
        with open(DEMO_FRAME, "rb") as f:
            data = f.read()
        cut = os.path.join(self.tmp, "cut.jpg")
        with open(cut, "wb") as f:
            f.write(data[:len(data) // 2])
        rc, out, err = self.image(cut)
        self.assertEqual(rc, 1, err)
        self.assertIn("truncated", err)
        self.assertEqual(out.strip(), "", "no result for a damaged image")

    def test_the_shipped_models_read_a_demo_frame_and_unknowns_are_null(self):
        empty = os.path.join(self.tmp, "empty.png")
        subprocess.run(["/usr/bin/python3", "-c", "import cv2, numpy; cv2.imwrite(%r, numpy.full((480, 640, 3), 90, numpy.uint8))" % empty],
                       check=True)
        rc, out, err = self.image(DEMO_FRAME, empty)
        self.assertEqual(rc, 0, err)
        found, nobody = [json.loads(line) for line in out.splitlines()]
        self.assertIsNotNone(found["user"], err)
        self.assertIsNotNone(found["gesture"], "the shipped hand stage classifies")
        self.assertIsInstance(found["distance_m"], float)
        self.assertIsNone(nobody["user"])
        self.assertIsNone(nobody["distance_m"], "no user: distance unknown, not 0.0")
        self.assertIsNone(nobody["bearing_rad"])
        self.assertIn("recognizer.json", err, "says where its models come from")

    def test_a_corrupted_model_is_refused_naming_both_files(self):
        models = os.path.join(self.tmp, "models")
        shutil.copytree(MODELS, models)
        onnx = os.path.join(models, "person_detector.onnx")
        with open(onnx, "r+b") as f:
            f.seek(os.path.getsize(onnx) // 2)
            block = f.read(2000)
            f.seek(os.path.getsize(onnx) // 2)
            f.write(bytes(b ^ 0x5A for b in block))
        rc, _, err = self.image("--models", models, DEMO_FRAME)
        self.assertEqual(rc, 1, err)
        self.assertIn(onnx, err)
        self.assertIn(os.path.join(models, "person_detector.json"), err)
        self.assertIn("record_model_hash.py", err)
        # The documented way back after a deliberate change: re-record, and it loads again.
        subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "scripts", "record_model_hash.py"), onnx], check=True,
                       capture_output=True)
        rc, _, err = self.image("--models", models, "--hand-locator", "none", DEMO_FRAME)
        self.assertEqual(rc, 0, err)


class HandPlacementTest(unittest.TestCase):
    """urgr_hand_placement on the shipped models and one demo frame whose raised hand was marked by hand
    (the user's right hand up beside the head, a stop): the pose finds the arm and its hand square
    holds the hand."""

    def test_the_pose_places_the_hand_of_a_raised_arm(self):
        tmp = tempfile.mkdtemp(prefix="urgr_hand_placement_test_")
        try:
            os.makedirs(os.path.join(tmp, "images"))
            shutil.copyfile(os.path.join(ROOT, "test", "fixtures", "demo", "frames", "frame_00030.jpg"),
                            os.path.join(tmp, "images", "stop.jpg"))
            with open(os.path.join(tmp, "labels.jsonl"), "w") as f:
                f.write(json.dumps({"image": "images/stop.jpg", "gesture": "stop", "distance_m": 4, "arm": "right",
                                    "person_box": [296, 93, 113, 259], "hand_box": [296, 95, 16, 27]}) + "\n")
            out_json = os.path.join(tmp, "placement.json")
            result = subprocess.run([os.path.join(BIN_DIR, "urgr_hand_placement"), "--dataset", tmp,
                                     "--out-json", out_json], capture_output=True, text=True, timeout=120)
            self.assertEqual(result.returncode, 0, result.stderr)
            with open(out_json) as f:
                placement = json.load(f)["all"]
            self.assertEqual(placement["records"], 1)
            self.assertEqual(placement["pose_arm_found"], 1.0)
            self.assertEqual(placement["pose_hit_rate"], 1.0, result.stdout)
            # End to end: the detector finds the user (the placement as at the labelled box); a second
            # record labels a person where nobody stands: missed, a miss for both placements.
            with open(os.path.join(tmp, "labels.jsonl"), "a") as f:
                f.write(json.dumps({"image": "images/stop.jpg", "gesture": "stop", "distance_m": 4, "arm": "right",
                                    "person_box": [20, 300, 40, 100], "hand_box": [30, 310, 8, 8]}) + "\n")
            result = subprocess.run([os.path.join(BIN_DIR, "urgr_hand_placement"), "--dataset", tmp, "--detector",
                                     "--out-json", out_json], capture_output=True, text=True, timeout=120)
            self.assertEqual(result.returncode, 0, result.stderr)
            with open(out_json) as f:
                report = json.load(f)
            self.assertEqual(report["boxes"], "detector")
            self.assertEqual(report["all"]["records"], 2)
            self.assertEqual(report["all"]["person_missed"], 0.5, result.stdout)
            self.assertEqual(report["all"]["pose_hit_rate"], 0.5, result.stdout)
            rc, err = run("urgr_hand_placement", "--dataset", os.path.join(tmp, "absent"))
            self.assertEqual(rc, 1)
            self.assertIn("absent", err)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    BIN_DIR = sys.argv.pop(1)
    unittest.main()
