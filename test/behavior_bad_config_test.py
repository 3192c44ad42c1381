#!/usr/bin/python3
"""behavior_node refuses to start on a bad behaviour YAML, and its error names the key and the value.

Each case starts the real node binary (through rosrun) with ~config_file pointing at a bad file and
expects a non-zero exit and a message naming what is wrong. The shipped config must start and run.
"""
import os
import signal
import subprocess
import tempfile
import time
import unittest

import roslib
import rospy
import rostest

SHIPPED = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "config", "behavior.yaml")

BAD_CONFIGS = [
    # (file content, fragments the error must contain)
    ("gestures:\n  pointing: {speed_mps: -0.3}\n", ["gestures.pointing.speed_mps", "-0.3"]),
    ("gestures:\n  wave: {behavior: halt}\n", ["gestures.wave", "not a gesture"]),
    ("gestures:\n  beckoning: {behavior: fly}\n", ["gestures.beckoning.behavior", "fly"]),
    ("gestures:\n  thumbs_up: {pitch_rad: 1.2}\n", ["gestures.thumbs_up.pitch_rad", "1.2"]),
    ("gestures:\n  beckoning: {max_yaw_speed: 9}\n", ["gestures.beckoning.max_yaw_speed", "9"]),
    ("recognition: {agreement_k: 9, agreement_n: 5}\n", ["recognition.agreement_k", "9"]),
    ("gesture_timeout_s: zero\n", ["gesture_timeout_s", "zero"]),
    ("rate_hz: 5000\n", ["rate_hz", "5000"]),
    ("gestures: {pointing: {speed_mps: 0.3}\n", ["not valid YAML"]),
]


# The binary itself, as roslaunch finds it: rosrun would skip it where the build folder is <package>/build.
BEHAVIOR_NODE = roslib.packages.find_node("urgr", "behavior_node")[0]


def run_node(config_path, seconds):
    """Starts behavior_node; returns (exit code or None if still running after `seconds`, stderr)."""
    process = subprocess.Popen(
        [BEHAVIOR_NODE, "_config_file:=" + config_path, "__name:=behavior_config_check"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.05)
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=10)
        return None, err
    _, err = process.communicate(timeout=10)
    return process.returncode, err


class BadConfigTest(unittest.TestCase):
    def test_bad_values_are_refused_and_named(self):
        with tempfile.TemporaryDirectory() as folder:
            for index, (content, fragments) in enumerate(BAD_CONFIGS):
                path = os.path.join(folder, "bad_%d.yaml" % index)
                with open(path, "w") as f:
                    f.write(content)
                code, err = run_node(path, 15.0)
                self.assertIsNotNone(code, "node kept running with %r" % content)
                self.assertNotEqual(code, 0, content)
                self.assertIn(path, err)
                for fragment in fragments:
                    self.assertIn(fragment, err, "error for %r does not name %r:\n%s" % (content, fragment, err))
                print("refused %r: %s" % (content.strip(), err.strip().splitlines()[-1]))

    def test_missing_file_is_named(self):
        code, err = run_node("/nonexistent/behavior.yaml", 15.0)
        self.assertNotEqual(code, 0)
        self.assertIsNotNone(code)
        self.assertIn("/nonexistent/behavior.yaml", err)

    def test_shipped_config_starts(self):
        code, err = run_node(SHIPPED, 3.0)
        self.assertIsNone(code, "the shipped config was refused:\n" + err)


if __name__ == "__main__":
    rospy.init_node("behavior_bad_config_test")
    rostest.rosrun("urgr", "behavior_bad_config", BadConfigTest)
