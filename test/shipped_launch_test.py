#!/usr/bin/python3
"""A user's launch file on the models that ship: every frame of the source gets exactly one
GestureStamped, with its stamp; every frame with a user is read by the shipped gesture model (one
probability per class).

Run by shipped_urgr.test, shipped_recognizer.test, shipped_offline.test and shipped_realtime.test
(~frames: how many frames the source holds; ~expect_params: parameters the launch must have set, e.g.
from a recognizer_params overlay)."""
import math
import time
import unittest

import rospy
import rostest
from sensor_msgs.msg import Image
from visualization_msgs.msg import Marker, MarkerArray

from urgr.msg import GestureStamped, HandLandmarks2D, Skeleton2D

NAMES = ["none", "pointing", "thumbs_down", "thumbs_up", "stop", "beckoning"]


class ShippedLaunchTest(unittest.TestCase):
    def test_the_parameters_asked_for_are_set(self):
        for name, value in rospy.get_param("~expect_params", {}).items():
            self.assertEqual(rospy.get_param(name), value, name)

    def test_every_frame_gets_one_classified_gesture(self):
        expected = rospy.get_param("~frames")
        frames, gestures, skeletons = [], [], []
        rospy.Subscriber("urgr/gesture", GestureStamped, gestures.append, queue_size=100)
        rospy.Subscriber("urgr/skeleton", Skeleton2D, skeletons.append, queue_size=100)
        hands = []
        rospy.Subscriber("urgr/hand_landmarks", HandLandmarks2D, hands.append, queue_size=100)
        rospy.Subscriber("camera/image_raw", Image, lambda m: frames.append(m.header.stamp), queue_size=100)
        figures = []  # markers_node's skeleton: the bones' LINE_LIST markers
        rospy.Subscriber("urgr/markers", MarkerArray, lambda a: figures.extend(
            m for m in a.markers if m.type == Marker.LINE_LIST and m.action == Marker.ADD), queue_size=100)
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
        # The shipped hand-landmark net: one message per frame; where it read a hand, 21 points on the
        # gesturing arm's side.
        self.assertEqual([h.header.stamp for h in hands], frames, "one urgr/hand_landmarks per frame")
        for g, h in zip(gestures, hands):
            if h.landmarks:
                self.assertEqual(len(h.landmarks), 21)
                self.assertEqual(h.side, g.arm)
                self.assertTrue(0.0 <= h.presence <= 1.0)
        rospy.loginfo("shipped launch: hands read on %d of %d frames", sum(1 for h in hands if h.landmarks), len(hands))
        with_range = [g for g in found if not math.isnan(g.distance)]
        self.assertGreaterEqual(len(with_range), len(found) - 1, "camera_info gives a distance")
        if rospy.get_param("~markers", False):
            self.check_skeleton_markers(figures, gestures)
        rospy.loginfo("shipped launch: %d frames, gestures %s, arms %s", len(gestures), [g.gesture_name for g in gestures],
                      [g.arm for g in gestures])

    def check_skeleton_markers(self, figures, gestures):
        """rviz's stick figure stands where the user is and is as tall as a person: the rendered user
        (~1.75 m) at the distance the recognizer gives."""
        distances = {g.header.stamp: g.distance for g in gestures if g.user_found and not math.isnan(g.distance)}
        drawn = [f for f in figures if f.header.stamp in distances]
        self.assertGreaterEqual(len(drawn), len(distances) - 1, "one skeleton figure per frame with a user position")
        for figure in drawn:
            self.assertEqual(len(figure.points) % 2, 0)
            self.assertGreaterEqual(len(figure.points), 2 * 10, "most bones of a person seen whole")
            depth = figure.points[0].z
            for p in figure.points:
                self.assertAlmostEqual(p.z, depth, places=4, msg="every keypoint at the user's depth")
            # The optical frame's z is the distance along the axis; the user stands near it at 4 m.
            self.assertAlmostEqual(depth, distances[figure.header.stamp], delta=0.5)
            height = max(p.y for p in figure.points) - min(p.y for p in figure.points)
            self.assertTrue(1.0 <= height <= 2.2, "figure %.2f m tall" % height)


if __name__ == "__main__":
    rospy.init_node("shipped_launch_test")
    rostest.rosrun("urgr", "shipped_launch", ShippedLaunchTest)
