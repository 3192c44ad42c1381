#!/usr/bin/python3
"""urgr_node end to end: stamps carried through, odd images converted or refused, node survives."""
import unittest

import numpy as np
import rospy
import rostest
from sensor_msgs.msg import Image

from urgr.msg import GestureStamped


def make_image(stamp, encoding, width, height, channels, dtype=np.uint8):
    msg = Image()
    msg.header.stamp = stamp
    msg.header.frame_id = "test_camera"
    msg.encoding = encoding
    msg.width, msg.height = width, height
    itemsize = np.dtype(dtype).itemsize
    msg.step = width * channels * itemsize
    rng = np.random.default_rng(stamp.secs)
    msg.data = rng.integers(0, 255, size=height * width * channels * itemsize, dtype=np.uint8).tobytes()
    return msg


class RecognizerGraphTest(unittest.TestCase):
    def setUp(self):
        self.received = []
        self.sub = rospy.Subscriber("urgr/gesture", GestureStamped, self.received.append, queue_size=100)
        self.pub = rospy.Publisher("camera/image_raw", Image, queue_size=1, latch=False)
        deadline = rospy.Time.now() + rospy.Duration(30)
        while (self.pub.get_num_connections() == 0 or self.sub.get_num_connections() == 0) and rospy.Time.now() < deadline:
            rospy.sleep(0.1)
        self.assertGreater(self.pub.get_num_connections(), 0, "urgr_node never subscribed to camera/image_raw")

    def send(self, msg):
        """Publishes one frame and waits until the node had time to answer it (queue of one)."""
        self.pub.publish(msg)
        deadline = rospy.Time.now() + rospy.Duration(5)
        while rospy.Time.now() < deadline:
            if any(g.header.stamp == msg.header.stamp for g in self.received):
                return True
            rospy.sleep(0.05)
        return False

    def test_stamps_and_bad_input(self):
        cases = [  # (stamp secs, encoding, width, height, channels, dtype, expect a GestureStamped)
            (101, "bgr8", 160, 120, 3, np.uint8, True),
            (102, "rgb8", 160, 120, 3, np.uint8, True),
            (103, "mono8", 160, 120, 1, np.uint8, True),
            (104, "bgra8", 160, 120, 4, np.uint8, True),
            (105, "16UC1", 160, 120, 1, np.uint16, False),
            (106, "32FC1", 160, 120, 1, np.float32, False),
            (107, "bgr8", 0, 0, 3, np.uint8, False),
            (108, "bgr8", 1, 1, 3, np.uint8, False),
            (109, "bgr8", 160, 120, 3, np.uint8, True),  # a good frame after the bad ones
        ]
        for secs, encoding, width, height, channels, dtype, expected in cases:
            answered = self.send(make_image(rospy.Time(secs), encoding, width, height, channels, dtype))
            self.assertEqual(answered, expected, "%s %dx%d: expected %s" % (encoding, width, height,
                                                                         "a gesture" if expected else "no gesture"))
        stamps = [g.header.stamp.secs for g in self.received]
        self.assertEqual(stamps, [c[0] for c in cases if c[-1]], "one GestureStamped per good frame, no repeats")
        for g in self.received:
            self.assertEqual(g.header.frame_id, "test_camera")
            self.assertTrue(g.user_found)
            self.assertEqual(len(g.probabilities), 6)
            self.assertAlmostEqual(sum(g.probabilities), 1.0, places=4)
            self.assertEqual(g.gesture, int(np.argmax(g.probabilities)))
            self.assertTrue(g.enhanced, "a 160x120 user is far enough for HQ-Net")
            self.assertEqual(g.persons, 1)

    def test_same_stamp_is_not_processed_twice(self):
        first = make_image(rospy.Time(201), "bgr8", 64, 48, 3)
        self.assertTrue(self.send(first))
        self.send(make_image(rospy.Time(201), "bgr8", 64, 48, 3))
        rospy.sleep(0.5)
        self.assertEqual([g.header.stamp.secs for g in self.received].count(201), 1)


if __name__ == "__main__":
    rospy.init_node("recognizer_graph_test")
    rostest.rosrun("urgr", "recognizer_graph", RecognizerGraphTest)
