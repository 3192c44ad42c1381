#!/usr/bin/python3
"""camera_node on test/fixtures/frames: every image once, in order, with a matching camera_info."""
import os
import unittest

import numpy as np
import rospy
import rostest
from sensor_msgs.msg import CameraInfo, Image

FIXTURES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fixtures", "frames")


def blue_of(msg):
    pixels = np.frombuffer(msg.data, np.uint8).reshape(msg.height, msg.width, 3)
    return int(pixels[0, 0, 0])  # bgr8: blue first


class CameraFolderTest(unittest.TestCase):
    def test_every_image_once_in_order_with_camera_info(self):
        images, infos = [], []
        rospy.Subscriber("camera/image_raw", Image, images.append, queue_size=100)
        rospy.Subscriber("camera/camera_info", CameraInfo, infos.append, queue_size=100)
        expected = len([f for f in os.listdir(FIXTURES) if f.endswith(".png")])
        deadline = rospy.Time.now() + rospy.Duration(20)
        # Wait until no new frame came for 1 s after the expected count, to catch extra frames.
        while rospy.Time.now() < deadline and not rospy.is_shutdown():
            count = len(images)
            rospy.sleep(1.0)
            if count >= expected and len(images) == count:
                break
        self.assertEqual(len(images), expected, "each image exactly once")
        self.assertEqual([blue_of(m) for m in images], [10 + 40 * i for i in range(expected)], "in name order")
        self.assertEqual([m.header.stamp for m in images], [m.header.stamp for m in infos[: len(images)]])
        for image, info in zip(images, infos):
            self.assertEqual(image.encoding, "bgr8")
            self.assertEqual(image.header.frame_id, "test_camera")
            self.assertEqual((info.width, info.height), (image.width, image.height))
            self.assertGreater(info.K[0], 0, "a field-of-view camera model when uncalibrated")
        stamps = [m.header.stamp for m in images]
        self.assertEqual(stamps, sorted(stamps))


if __name__ == "__main__":
    rospy.init_node("camera_folder_test")
    rostest.rosrun("urgr", "camera_folder", CameraFolderTest)
