#!/usr/bin/python3
"""Every urgr command-line tool refuses a bad flag or value with exit status 2 and one line naming the
tool, the flag and the value, and never aborts (std::stoi on `--frames abc` used to end a tool with
"terminate called ..." and SIGABRT).

  /usr/bin/python3 test/tools_cli_test.py BIN_DIR      (BIN_DIR holds the tools)"""
import os
import subprocess
import sys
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


if __name__ == "__main__":
    BIN_DIR = sys.argv.pop(1)
    unittest.main()
