#!/usr/bin/python3
"""Pixel test of the overlay users see in rviz: on a real photo of a person, urgr/image_annotated must
show the user's box in urgr::kUserBoxColor on the edges of GestureStamped.user_roi (same stamp), a
colour the photo did not have there, and not elsewhere in the box's interior."""
import os
import re
import unittest

import cv2
import numpy as np
import rospy
import rostest
from sensor_msgs.msg import Image

from urgr.msg import GestureStamped

HERE = os.path.dirname(os.path.abspath(__file__))
PHOTO = "/usr/lib/python3/dist-packages/skimage/data/astronaut.png"  # python3-skimage (install_deps.sh)


def user_box_colour():
    """urgr::kUserBoxColor (BGR) read from the header, so the test follows the one definition."""
    with open(os.path.join(HERE, "..", "include", "urgr", "perception", "annotate.hpp")) as f:
        match = re.search(r"kUserBoxColor\((\d+),\s*(\d+),\s*(\d+)\)", f.read())
    assert match, "kUserBoxColor not found in include/urgr/perception/annotate.hpp"
    return tuple(int(v) for v in match.groups())


def edge_pixels(image, x, y, w, h):
    """Pixels of the left and right edges (2 px, as drawn), middle 80% of the height: the labels
    above and below the box may cover the top and bottom edges."""
    y0, y1 = y + h // 10, y + h - h // 10
    return np.concatenate([image[y0:y1, x:x + 2].reshape(-1, 3), image[y0:y1, x + w - 2:x + w].reshape(-1, 3)])


class OverlayTest(unittest.TestCase):
    def test_user_box_is_drawn_where_the_recognizer_put_it(self):
        photo = cv2.imread(PHOTO, cv2.IMREAD_COLOR)
        self.assertIsNotNone(photo, "%s missing: run scripts/install_deps.sh (python3-skimage)" % PHOTO)
        annotated, gestures = {}, {}
        rospy.Subscriber("urgr/image_annotated", Image, lambda m: annotated.setdefault(m.header.stamp, m), queue_size=5)
        rospy.Subscriber("urgr/gesture", GestureStamped, lambda m: gestures.setdefault(m.header.stamp, m), queue_size=5)
        pub = rospy.Publisher("camera/image_raw", Image, queue_size=1)
        deadline = rospy.Time.now() + rospy.Duration(30)
        while pub.get_num_connections() == 0 and rospy.Time.now() < deadline:
            rospy.sleep(0.1)
        rospy.sleep(1.0)  # let urgr_node see our image_annotated subscription
        msg = Image()
        msg.header.stamp = rospy.Time(42)
        msg.header.frame_id = "camera_optical_frame"
        msg.height, msg.width = photo.shape[:2]
        msg.encoding, msg.step = "bgr8", photo.shape[1] * 3
        msg.data = photo.tobytes()
        pub.publish(msg)
        deadline = rospy.Time.now() + rospy.Duration(30)
        while (msg.header.stamp not in annotated or msg.header.stamp not in gestures) and rospy.Time.now() < deadline:
            rospy.sleep(0.1)
        self.assertIn(msg.header.stamp, gestures, "no urgr/gesture for the photo")
        self.assertIn(msg.header.stamp, annotated, "no urgr/image_annotated with the photo's stamp")
        g = gestures[msg.header.stamp]
        self.assertTrue(g.user_found, "the detector found nobody in %s" % PHOTO)
        roi = g.user_roi
        x, y, w, h = roi.x_offset, roi.y_offset, roi.width, roi.height
        self.assertGreater(w, 20)
        self.assertGreater(h, 20)
        a = annotated[msg.header.stamp]
        self.assertEqual((a.width, a.height, a.encoding), (photo.shape[1], photo.shape[0], "bgr8"))
        drawn = np.frombuffer(a.data, np.uint8).reshape(a.height, a.width, 3)
        if os.environ.get("URGR_OVERLAY_SAVE"):
            cv2.imwrite(os.environ["URGR_OVERLAY_SAVE"], drawn)
        colour = np.array(user_box_colour(), np.uint8)
        on_edges = np.all(edge_pixels(drawn, x, y, w, h) == colour, axis=1).mean()
        before = np.all(edge_pixels(photo, x, y, w, h) == colour, axis=1).mean()
        self.assertGreater(on_edges, 0.95, "only %.0f%% of the box edges are kUserBoxColor" % (100 * on_edges))
        self.assertLess(before, 0.05, "the photo itself had the box colour there")
        inner = drawn[y + h // 4:y + 3 * h // 4, x + w // 4:x + 3 * w // 4].reshape(-1, 3)
        self.assertLess(np.all(inner == colour, axis=1).mean(), 0.01, "box colour inside the box")
        # a box shifted by a few pixels would fail: the edges 6 px inside are not drawn
        shifted = np.all(edge_pixels(drawn, x + 6, y, w - 12, h) == colour, axis=1).mean()
        self.assertLess(shifted, 0.2)


if __name__ == "__main__":
    rospy.init_node("overlay_test")
    rostest.rosrun("urgr", "overlay", OverlayTest)
