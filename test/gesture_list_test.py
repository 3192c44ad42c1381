#!/usr/bin/python3
"""The gesture classes have one source, include/urgr/common/gestures.def (the C++ enum is generated from it):
the message constants and comments, the shipped models' sidecars, the behaviour YAML and the Python
package must agree with it.

  PYTHONPATH=. /usr/bin/python3 test/gesture_list_test.py   (from the repository's root)"""
import glob
import json
import os
import re
import tempfile
import unittest

import yaml

from training.urgr_train.gestures import GESTURES, GESTURES_DEF, read_gesture_list

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def read(relative):
    with open(os.path.join(ROOT, relative), encoding="utf-8") as f:
        return f.read()


def msg_constants(text):
    return [(name, int(value)) for name, value in re.findall(r"^uint8 ([A-Z_][A-Z0-9_]*)=(\d+)", text, re.M)]


class GestureListTest(unittest.TestCase):
    entries = read_gesture_list()

    def test_the_list_is_the_six_gestures_in_id_order(self):
        # The order is the paper authors' label order; a reordering renumbers every model and message.
        self.assertEqual(GESTURES, ["none", "pointing", "thumbs_down", "thumbs_up", "stop", "beckoning"])

    def test_gesture_stamped_defines_one_constant_per_gesture(self):
        expected = [(e.constant, e.id) for e in self.entries]
        self.assertEqual(msg_constants(read("msg/GestureStamped.msg")), expected)

    def test_gesture_stamped_documents_the_names_in_id_order(self):
        line = next(l for l in read("msg/GestureStamped.msg").splitlines() if l.startswith("string gesture_name"))
        self.assertEqual(re.findall(r'"([a-z_]+)"', line), GESTURES, line)

    def test_gesture_label_uses_the_gesture_stamped_constants(self):
        text = read("msg/GestureLabel.msg")
        self.assertEqual(msg_constants(text), [], "GestureLabel must not keep its own copy of the ids")
        line = next(l for l in text.splitlines() if l.startswith("uint8 gesture "))
        self.assertIn("GestureStamped constants", line)

    def test_every_shipped_classifier_names_each_gesture_once(self):
        sidecars = sorted(glob.glob(os.path.join(ROOT, "models", "**", "*.json"), recursive=True))
        checked = 0
        for path in sidecars:
            with open(path, encoding="utf-8") as f:
                doc = json.load(f)
            if "classes" not in doc:
                continue
            checked += 1
            # A model may order its outputs its own way; it must name every gesture exactly once.
            self.assertEqual(sorted(doc["classes"]), sorted(GESTURES), os.path.relpath(path, ROOT))
        self.assertGreater(checked, 0, "no shipped sidecar with classes")

    def test_the_behaviour_yaml_configures_every_gesture(self):
        config = yaml.safe_load(read("config/behavior.yaml"))
        self.assertEqual(sorted(config["gestures"]), sorted(GESTURES))

    def test_the_python_packages_read_the_same_list(self):
        from training import urgr_train
        from training.synth import body
        self.assertEqual(urgr_train.GESTURES, GESTURES)
        self.assertEqual(body.GESTURES, GESTURES)


class GestureListParserTest(unittest.TestCase):
    def parse(self, text):
        with tempfile.NamedTemporaryFile("w", suffix=".def", delete=False) as f:
            f.write(text)
        try:
            return read_gesture_list(f.name)
        finally:
            os.unlink(f.name)

    def test_it_reads_the_shipped_file(self):
        self.assertEqual(read_gesture_list(GESTURES_DEF)[2].enumerator, "ThumbsDown")

    def test_comments_and_blank_lines_are_skipped(self):
        entries = self.parse("// a comment\n\nURGR_GESTURE(0, none, None, NONE)\nURGR_GESTURE(1, wave, Wave, WAVE)\n")
        self.assertEqual([e.name for e in entries], ["none", "wave"])

    def test_ids_out_of_order_are_an_error_naming_the_line(self):
        with self.assertRaisesRegex(ValueError, r":2: id 2, expected 1"):
            self.parse("URGR_GESTURE(0, none, None, NONE)\nURGR_GESTURE(2, wave, Wave, WAVE)\n")

    def test_another_line_is_an_error(self):
        with self.assertRaisesRegex(ValueError, "not a URGR_GESTURE"):
            self.parse("URGR_GESTURE(0, none, None)\n")


if __name__ == "__main__":
    unittest.main()
