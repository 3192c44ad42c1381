#!/usr/bin/python3
"""A user's launch file on the models that ship: every frame of the source gets exactly one
GestureStamped, with its stamp; every frame with a user is read by the shipped gesture model (one
probability per class).

Run by shipped_urgr.test, shipped_recognizer.test and shipped_offline.test (~frames: how many frames
the source holds)."""
import math
import time
import unittest

import rospy
import rostest
from sensor_msgs.msg import Image

from urgr.msg import GestureStamped, Skeleton2D

NAMES = ["none", "pointing", "thumbs_down", "thumbs_up", "stop", "beckoning"]


class ShippedLaunchTest(unittest.TestCase):
    def test_every_frame_gets_one_classified_gesture(self):
        expected = rospy.get_param("~frames")
        frames, gestures, skeletons = [], [], []
        rospy.Subscriber("urgr/gesture", GestureStamped, gestures.append, queue_size=100)
        rospy.Subscriber("urgr/skeleton", Skeleton2D, skeletons.append, queue_size=100)
        rospy.Subscriber("camera/image_raw", Image, lambda m: frames.append(m.header.stamp), queue_size=100)
        # Wall time: offline.launch runs on the bag's clock, which jumps to the bag's stamps.
        deadline = time.monotonic() + rospy.get_param("~timeout", 90.0)
        while not rospy.is_shutdown() and time.monotonic() < deadline and (
                len(frames) < expected or len(gestures) < len(frames)):
            time.sleep(0.2)
        time.sleep(2.0)  # anything extra would arrive now
        self.assertEqual(len(frames), expected, "the source's frames")
        self.assertEqual([g.header.stamp for g in gestures], frames, "one GestureStamped per frame, in order")
        rospy.loginfo("shipped launch: %s", [(g.user_found, g.persons, g.gesture_name, round(g.distance, 1))
                                              for g in gestures])
        # The rendered user is not found on every frame (the tracked window loses this figure on the
        # last frames of the folder); every frame with a user must be classified.
        found = [g for g in gestures if g.user_found]
        self.assertGreaterEqual(len(found), 0.75 * expected, "the shipped detector finds the user at 4 m")
        for g in gestures:
            if not g.user_found:
                self.assertEqual((g.gesture_name, g.probabilities), ("none", ()), "no user: NONE, unclassified")
                continue
            self.assertTrue(g.hand_located, "the shipped gesture model is the hand stage")
            self.assertEqual(len(g.probabilities), 6, "classified by the shipped gesture model")
            self.assertAlmostEqual(sum(g.probabilities), 1.0, places=3)
            self.assertEqual(g.gesture_name, NAMES[g.gesture])
            self.assertAlmostEqual(g.confidence, max(g.probabilities), places=5)
            self.assertFalse(g.enhanced, "no HQ-Net ships")
        # The shipped pose net: one skeleton per frame with the frame's stamp, 18 points on the user.
        self.assertEqual([k.header.stamp for k in skeletons], frames, "one urgr/skeleton per frame")
        for g, k in zip(gestures, skeletons):
            if not g.user_found:
                self.assertEqual(len(k.skeleton), 0)
                continue
            self.assertEqual(len(k.skeleton), 18)
            for p in k.skeleton:
                if p.c >= 0.3:
                    self.assertTrue(0.0 <= p.x <= 1.0 and 0.0 <= p.y <= 1.0, (p.x, p.y))
            self.assertIn(g.arm, ("", "left", "right"))
        with_range = [g for g in found if not math.isnan(g.distance)]
        self.assertGreaterEqual(len(with_range), len(found) - 1, "camera_info gives a distance")
        rospy.loginfo("shipped launch: %d frames, gestures %s, arms %s", len(gestures), [g.gesture_name for g in gestures],
                      [g.arm for g in gestures])


if __name__ == "__main__":
    rospy.init_node("shipped_launch_test")
    rostest.rosrun("urgr", "shipped_launch", ShippedLaunchTest)
