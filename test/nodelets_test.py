#!/usr/bin/python3
"""Camera + recognizer nodelets: one GestureStamped per published frame, stamps carried through."""
import math
import os
import unittest

import rospy
import rostest
from sensor_msgs.msg import Image

from urgr.msg import GestureStamped

FIXTURES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fixtures", "frames")


class NodeletsTest(unittest.TestCase):
    def test_one_gesture_per_frame(self):
        frames, gestures = [], []
        rospy.Subscriber("urgr/gesture", GestureStamped, gestures.append, queue_size=100)
        rospy.Subscriber("camera/image_raw", Image, lambda m: frames.append(m.header.stamp), queue_size=100)
        expected = len([f for f in os.listdir(FIXTURES) if f.endswith(".png")])
        deadline = rospy.Time.now() + rospy.Duration(30)
        while rospy.Time.now() < deadline and (len(frames) < expected or len(gestures) < len(frames)):
            rospy.sleep(0.2)
        rospy.sleep(1.0)  # anything extra would arrive now
        self.assertEqual(len(frames), expected)
        self.assertEqual([g.header.stamp for g in gestures], frames)
        for g in gestures:
            self.assertEqual(len(g.probabilities), 6)
        # The first frame may beat its camera_info to the recognizer; from then on the camera is known.
        for g in gestures[1:]:
            self.assertFalse(math.isnan(g.distance), "camera_info (field-of-view model) gives a distance")


if __name__ == "__main__":
    rospy.init_node("nodelets_test")
    rostest.rosrun("urgr", "nodelets", NodeletsTest)
