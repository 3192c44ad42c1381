#!/usr/bin/python3
"""urgr_eval and urgr_dataset_bag end to end, no ROS master: a bag written here with known labels and
frames whose classification the test decides (a colour classifier, test/tools/make_colour_classifier.py)
must give exactly the expected confusion matrix and per-bin accuracy in report.json; dataset -> bag ->
dataset must keep every image (pixel for pixel) and every label key.

  /usr/bin/python3 test/eval_tools_test.py BIN_DIR      (BIN_DIR holds urgr_eval and urgr_dataset_bag;
                                                         run inside the catkin devel environment)"""
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import cv2
import numpy as np
import rosbag
import rospy
from sensor_msgs.msg import CameraInfo, Image

from urgr.msg import GestureLabel

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "tools"))
import make_colour_classifier as colour  # noqa: E402

GESTURES = ["none", "pointing", "thumbs_down", "thumbs_up", "stop", "beckoning"]
BINS = [(2, 5), (5, 10), (10, 15), (15, 20), (20, 25), (25, 28)]
BIN_DIR = None

# (true gesture, gesture whose colour the frame shows = what the classifier will answer, distance m)
FRAMES = [
    ("stop", "stop", 3.0), ("stop", "thumbs_up", 4.5), ("pointing", "pointing", 2.0),
    ("thumbs_up", "thumbs_up", 7.0), ("beckoning", "beckoning", 9.9),
    ("thumbs_down", "stop", 12.0), ("none", "none", 14.0), ("pointing", "beckoning", 10.0),
    ("beckoning", "beckoning", 18.0),
    ("stop", "stop", 24.0), ("thumbs_up", "none", 21.0),
    ("none", "none", 28.0),                 # the last bin includes its upper edge
    ("pointing", "pointing", float("nan")),  # no distance: overall numbers only
]
MONO_FRAME = ("stop", "stop", 5.0)        # a mono8 white frame: converted, read as stop
TINY_FRAME = ("stop", None, 16.0)         # 8x8: the recognizer refuses it -> dropped


def run(*args):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=300)


def bin_of(distance):
    for i, (low, high) in enumerate(BINS):
        if low <= distance < high or (i == len(BINS) - 1 and distance == high):
            return i
    return None


def image_msg(stamp, pixels, encoding):
    msg = Image()
    msg.header.stamp = stamp
    msg.header.frame_id = "camera_optical_frame"
    msg.height, msg.width = pixels.shape[:2]
    msg.encoding = encoding
    msg.step = msg.width * (1 if pixels.ndim == 2 else pixels.shape[2])
    msg.data = np.ascontiguousarray(pixels).tobytes()
    return msg


def label_msg(stamp, gesture, distance):
    msg = GestureLabel()
    msg.header.stamp = stamp
    msg.gesture = GESTURES.index(gesture)
    msg.gesture_name = gesture
    msg.distance = distance
    msg.arm = "right"
    return msg


def solid(gesture, width=64, height=48):
    return np.full((height, width, 3), colour.bgr255(gesture), np.uint8)


class EvalToolsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="urgr_eval_test_")
        cls.model = colour.build(os.path.join(cls.tmp, "model"))
        cls.bag = os.path.join(cls.tmp, "known.bag")
        cls.expected_scored = []  # (truth, predicted, distance) of every processed labelled frame
        with rosbag.Bag(cls.bag, "w") as bag:
            t = rospy.Time(50)
            info = CameraInfo()
            info.header.stamp = t
            info.width, info.height = 64, 48
            info.K = [50, 0, 32, 0, 50, 24, 0, 0, 1]
            bag.write("/camera/camera_info", info, t)
            for i, (truth, shown, distance) in enumerate(FRAMES):
                stamp = rospy.Time(100 + i)
                bag.write("/camera/image_raw", image_msg(stamp, solid(shown), "bgr8"), stamp)
                bag.write("/urgr/label", label_msg(stamp, truth, distance), stamp)
                cls.expected_scored.append((truth, shown, distance))
            stamp = rospy.Time(200)
            bag.write("/camera/image_raw", image_msg(stamp, np.full((48, 64), 255, np.uint8), "mono8"), stamp)
            bag.write("/urgr/label", label_msg(stamp, MONO_FRAME[0], MONO_FRAME[2]), stamp)
            cls.expected_scored.append(MONO_FRAME)
            stamp = rospy.Time(201)
            bag.write("/camera/image_raw", image_msg(stamp, solid("stop", 8, 8), "bgr8"), stamp)
            bag.write("/urgr/label", label_msg(stamp, TINY_FRAME[0], TINY_FRAME[2]), stamp)
            stamp = rospy.Time(202)  # a frame nobody labelled
            bag.write("/camera/image_raw", image_msg(stamp, solid("pointing"), "bgr8"), stamp)
            stamp = rospy.Time(203)  # a label whose frame is missing
            bag.write("/urgr/label", label_msg(stamp, "stop", 3.0), stamp)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def eval(self, *args):
        return run(os.path.join(BIN_DIR, "urgr_eval"), "--detector", "", "--hqnet", "", "--classifier", self.model,
                   *args)

    def expected_confusion(self, rows):
        matrix = [[0] * 6 for _ in GESTURES]
        for truth, predicted, _ in rows:
            matrix[GESTURES.index(truth)][GESTURES.index(predicted)] += 1
        return matrix

    def test_bag_report_has_the_exact_confusion_matrix_and_per_bin_accuracy(self):
        out = os.path.join(self.tmp, "report_bag")
        result = self.eval("--bag", self.bag, "--out", out, "--no-plots")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("1 had no label", result.stdout)
        with open(os.path.join(out, "report.json")) as f:
            report = json.load(f)
        self.assertEqual(report["confusion"], self.expected_confusion(self.expected_scored))
        frames = report["frames"]
        self.assertEqual(frames["labelled"], len(self.expected_scored) + 1)
        self.assertEqual(frames["processed"], len(self.expected_scored))
        self.assertEqual(frames["dropped"], 1)
        self.assertEqual(frames["unlabelled"], 1)
        self.assertEqual(frames["without_distance"], 1)
        self.assertEqual(report["run"]["bag"]["labels_without_frame"], 1)
        correct = sum(t == p for t, p, _ in self.expected_scored)
        self.assertEqual(report["accuracy"], correct / len(self.expected_scored))
        for i, (low, high) in enumerate(BINS):
            rows = [r for r in self.expected_scored if not math.isnan(r[2]) and bin_of(r[2]) == i]
            got = report["per_bin"][i]
            self.assertEqual(got["bin"], "%d-%d" % (low, high))
            self.assertEqual(got["frames"], len(rows), got)
            self.assertEqual(got["accuracy"], sum(t == p for t, p, _ in rows) / len(rows), got)
            self.assertEqual(got["confusion"], self.expected_confusion(rows))
            self.assertEqual(got["dropped"], 1 if i == bin_of(TINY_FRAME[2]) else 0)
        self.assertEqual(report["per_bin"][1]["frames"], 3, "the mono8 frame was converted and scored")
        for g in GESTURES:
            support = sum(t == g for t, _, _ in self.expected_scored)
            predicted = sum(p == g for _, p, _ in self.expected_scored)
            hits = sum(t == g == p for t, p, _ in self.expected_scored)
            got = report["per_class"][g]
            self.assertEqual((got["support"], got["predicted"], got["true_positives"]), (support, predicted, hits), g)
            self.assertEqual(got["recall"], hits / support if support else None, g)
        self.assertEqual(report["per_metre"][12]["frames"], 1)
        self.assertGreater(report["latency_ms"]["classify"]["count"], 0)
        for name in ("summary.md", "frames.csv", "per_bin.csv", "per_metre.csv", "per_class.csv", "confusion.csv",
                     "confusion_per_bin.csv", "latency.csv"):
            self.assertTrue(os.path.isfile(os.path.join(out, name)), name)

    def test_behaviour_replay_scores_what_the_gesture_filter_lets_through(self):
        # The colour classifier's solid-colour confidences are 0.44-0.55, so the filter's threshold is
        # lowered to 0.4 in the YAML given (the shipped 0.8 would let nothing through).
        config = os.path.join(self.tmp, "behavior_replay.yaml")
        with open(config, "w") as f:
            f.write("recognition:\n  confidence_threshold: 0.4\n  agreement_k: 4\n  agreement_n: 5\n")
        sequence = ([("stop", "stop")] * 5 + [("none", "none")] * 6 + [("none", "thumbs_up")] * 5
                    + [("thumbs_down", "pointing")] * 5)
        bag_path = os.path.join(self.tmp, "sequence.bag")
        with rosbag.Bag(bag_path, "w") as bag:
            for i, (truth, shown) in enumerate(sequence):
                stamp = rospy.Time(300 + i)
                bag.write("/camera/image_raw", image_msg(stamp, solid(shown), "bgr8"), stamp)
                bag.write("/urgr/label", label_msg(stamp, truth, 10.0), stamp)
        out = os.path.join(self.tmp, "report_replay")
        result = self.eval("--bag", bag_path, "--out", out, "--no-plots", "--behavior", config)
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("behaviour replay", result.stdout)
        with open(os.path.join(out, "report.json")) as f:
            replay = json.load(f)["run"]["behavior_replay"]
        self.assertEqual(replay["confidence_threshold"], 0.4)
        self.assertEqual((replay["frames"], replay["triggers"], replay["right"], replay["on_none"],
                          replay["another_gesture"]), (len(sequence), 3, 1, 1, 1), replay)
        self.assertEqual((replay["gesture_spans"], replay["spans_with_right_trigger"]), (2, 1))
        self.assertEqual(replay["triggered"][GESTURES.index("none")][GESTURES.index("thumbs_up")], 1)
        # Frames in no defined order cannot be replayed; a config that does not load is an error.
        dataset = os.path.join(self.tmp, "replay_dataset")
        os.makedirs(dataset, exist_ok=True)
        open(os.path.join(dataset, "labels.jsonl"), "w").close()
        result = self.eval("--dataset", dataset, "--behavior", config, "--out", os.path.join(self.tmp, "r_replay1"))
        self.assertEqual(result.returncode, 2)
        self.assertIn("--behavior needs frames in order", result.stderr)
        result = self.eval("--bag", bag_path, "--behavior", os.path.join(self.tmp, "no_such.yaml"),
                           "--out", os.path.join(self.tmp, "r_replay2"))
        self.assertEqual(result.returncode, 1)
        self.assertIn("--behavior", result.stderr)
        self.assertIn("no_such.yaml", result.stderr)

    def test_the_same_bag_gives_the_same_report(self):
        reports = []
        for n in range(2):
            out = os.path.join(self.tmp, "report_repeat%d" % n)
            self.assertEqual(self.eval("--bag", self.bag, "--out", out, "--no-plots").returncode, 0)
            with open(os.path.join(out, "report.json")) as f:
                report = json.load(f)
            reports.append((report["confusion"], report["per_bin"], report["per_metre"], report["frames"]))
        self.assertEqual(reports[0], reports[1])

    def test_missing_topics_and_bad_input_fail_clearly(self):
        result = self.eval("--bag", self.bag, "--label-topic", "/nope", "--out", os.path.join(self.tmp, "r1"))
        self.assertEqual(result.returncode, 1)
        self.assertIn("no label topic /nope", result.stderr)
        self.assertIn("/urgr/label (urgr/GestureLabel)", result.stderr, "lists the topics the bag has")
        result = self.eval("--bag", self.bag, "--image-topic", "/camera/other", "--out", os.path.join(self.tmp, "r2"))
        self.assertEqual(result.returncode, 1)
        self.assertIn("no image topic /camera/other", result.stderr)
        result = self.eval("--bag", self.bag, "--image-topic", "/urgr/label", "--out", os.path.join(self.tmp, "r3"))
        self.assertEqual(result.returncode, 1)
        self.assertIn("not sensor_msgs/Image", result.stderr)
        missing = os.path.join(self.tmp, "missing.bag")
        result = self.eval("--bag", missing, "--out", os.path.join(self.tmp, "r4"))
        self.assertEqual(result.returncode, 1)
        self.assertIn(missing, result.stderr)
        self.assertEqual(self.eval("--bag", self.bag, "--bins", "5-2").returncode, 2)
        self.assertEqual(self.eval("--bag", self.bag, "--dataset", self.tmp).returncode, 2)
        result = run(os.path.join(BIN_DIR, "urgr_eval"), "--classifier", os.path.join(self.tmp, "nope.onnx"),
                     "--bag", self.bag)
        self.assertEqual(result.returncode, 1)
        self.assertIn("nope", result.stderr)

    def make_dataset(self, folder):
        """Three records: JPEG with a high-resolution pair, PNG with a camera block, one without distance."""
        os.makedirs(os.path.join(folder, "images"))
        os.makedirs(os.path.join(folder, "hr"))
        rng = np.random.default_rng(3)
        records = []
        specs = [("a.jpg", "thumbs_up", 12.5, "left", True, False), ("b.png", "stop", 3.25, None, False, True),
                 ("c.png", "beckoning", None, "right", False, False)]
        for name, gesture, distance, arm, with_hr, with_camera in specs:
            cv2.imwrite(os.path.join(folder, "images", name), rng.integers(0, 256, (48, 64, 3), dtype=np.uint8))
            record = {"image": "images/" + name, "gesture": gesture, "distance_m": distance,
                      "person_box": [3, 4, 20.5, 40], "arm": arm, "split": "test", "seed": 11, "background": "bg1",
                      "operator": {"name": "test", "note": "free keys survive"}}
            if with_hr:
                cv2.imwrite(os.path.join(folder, "hr", name), rng.integers(0, 256, (96, 96, 3), dtype=np.uint8))
                record["hr_image"] = "hr/" + name
            if with_camera:
                record["camera"] = {"fx": 500.0, "fy": 500.0, "cx": 32.0, "cy": 24.0, "width": 64, "height": 48,
                                    "height_m": 1.1, "pitch_rad": 0.05}
            records.append(record)
        with open(os.path.join(folder, "labels.jsonl"), "w") as f:
            for record in records:
                f.write(json.dumps(record) + "\n")
        return records

    def test_dataset_bag_dataset_round_trip_keeps_every_image_and_label(self):
        source = os.path.join(self.tmp, "ds_source")
        records = self.make_dataset(source)
        bag = os.path.join(self.tmp, "ds.bag")
        back = os.path.join(self.tmp, "ds_back")
        tool = os.path.join(BIN_DIR, "urgr_dataset_bag")
        result = run(tool, "to-bag", source, bag)
        self.assertEqual(result.returncode, 0, result.stderr)
        with rosbag.Bag(bag) as b:
            info = b.get_type_and_topic_info().topics
            self.assertEqual(info["/camera/image_raw"].msg_type, "sensor_msgs/Image")
            self.assertEqual(info["/camera/image_raw"].message_count, 3)
            self.assertEqual(info["/camera/camera_info"].message_count, 3)
            self.assertEqual(info["/urgr/label"].message_count, 3)
            encodings = {m.encoding for _, m, _ in b.read_messages(topics=["/camera/image_raw"])}
            self.assertEqual(encodings, {"bgr8"}, "raw pixels, never JPEG")
        result = run(tool, "to-dataset", bag, back)
        self.assertEqual(result.returncode, 0, result.stderr)
        with open(os.path.join(back, "labels.jsonl")) as f:
            returned = [json.loads(line) for line in f]
        self.assertEqual(len(returned), len(records))
        for original, copy in zip(records, returned):
            for key in ("image", "hr_image"):
                if key in original:
                    a = cv2.imread(os.path.join(source, original[key]), cv2.IMREAD_COLOR)
                    b = cv2.imread(os.path.join(back, copy[key]), cv2.IMREAD_COLOR)
                    self.assertIsNotNone(b, copy[key])
                    self.assertTrue(np.array_equal(a, b), "%s changed in the round trip" % original[key])
                else:
                    self.assertNotIn(key, copy)
            strip = lambda r: {k: v for k, v in r.items() if k not in ("image", "hr_image")}  # noqa: E731
            self.assertEqual(strip(copy), strip(original))
        # the dataset mode of urgr_eval reads the round-tripped folder
        result = self.eval("--dataset", back, "--out", os.path.join(self.tmp, "report_ds"), "--no-plots")
        self.assertEqual(result.returncode, 0, result.stderr)
        with open(os.path.join(self.tmp, "report_ds", "report.json")) as f:
            self.assertEqual(json.load(f)["frames"]["processed"], 3)

    def test_bag_to_dataset_fails_clearly_without_labels(self):
        bag = os.path.join(self.tmp, "nolabels.bag")
        with rosbag.Bag(bag, "w") as b:
            b.write("/camera/image_raw", image_msg(rospy.Time(1), solid("stop"), "bgr8"), rospy.Time(1))
        result = run(os.path.join(BIN_DIR, "urgr_dataset_bag"), "to-dataset", bag, os.path.join(self.tmp, "x"))
        self.assertEqual(result.returncode, 1)
        self.assertIn("no urgr/GestureLabel on /urgr/label", result.stderr)

    def test_plots_are_drawn_when_matplotlib_is_there(self):
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            self.skipTest("matplotlib missing for /usr/bin/python3 (apt install python3-matplotlib)")
        out = os.path.join(self.tmp, "report_plots")
        result = self.eval("--bag", self.bag, "--out", out)
        self.assertEqual(result.returncode, 0, result.stderr)
        for name in ("accuracy_vs_distance.png", "confusion.png", "latency.png"):
            image = cv2.imread(os.path.join(out, name))
            self.assertIsNotNone(image, "%s not written: %s" % (name, result.stderr))
            self.assertGreater(image.shape[0], 100)


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    BIN_DIR = sys.argv.pop(1)
    unittest.main()
