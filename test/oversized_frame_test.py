#!/usr/bin/python3
"""urgr_node on the shipped models and one 8000x6000 frame among 640x480 ones: the big frame is
refused before any copy (no GestureStamped for it), the others are answered, and the node's resident
memory afterwards stays under the 400 MB goal (it stayed at ~440 MB when the frame was processed and
its buffers kept in the heap)."""
import time
import unittest
import xmlrpc.client

import cv2
import rosgraph
import rospy
import rostest
from sensor_msgs.msg import Image

from urgr.msg import GestureStamped

RSS_LIMIT_MB = 400.0


def image_message(bgr, stamp):
    msg = Image()
    msg.header.stamp = stamp
    msg.header.frame_id = "camera_optical_frame"
    msg.height, msg.width = bgr.shape[:2]
    msg.encoding = "bgr8"
    msg.step = msg.width * 3
    msg.data = bgr.tobytes()
    return msg


def rss_mb(pid):
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise AssertionError("no VmRSS for pid %d" % pid)


class OversizedFrameTest(unittest.TestCase):
    def test_an_oversized_frame_is_refused_and_leaves_no_memory_behind(self):
        frame = cv2.imread(rospy.get_param("~frame"), cv2.IMREAD_COLOR)
        self.assertIsNotNone(frame)
        huge = cv2.resize(frame, (8000, 6000), interpolation=cv2.INTER_NEAREST)
        gestures = []
        rospy.Subscriber("urgr/gesture", GestureStamped, gestures.append, queue_size=100)
        pub = rospy.Publisher("camera/image_raw", Image, queue_size=1)
        deadline = time.monotonic() + 60
        while pub.get_num_connections() == 0 and time.monotonic() < deadline:
            time.sleep(0.1)
        pid = xmlrpc.client.ServerProxy(rosgraph.Master("/oversized_frame_test").lookupNode("/urgr")).getPid("/t")[2]
        stamps = []

        def send(bgr):
            stamp = rospy.Time.now()
            stamps.append(stamp)
            pub.publish(image_message(bgr, stamp))
            time.sleep(1.5)  # one frame at a time: the recognizer's queue holds one

        for _ in range(3):
            send(frame)
        before = rss_mb(pid)
        send(huge)
        huge_stamp = stamps[-1]
        time.sleep(2.0)
        for _ in range(3):
            send(frame)
        time.sleep(2.0)
        after = rss_mb(pid)
        rospy.loginfo("oversized frame: urgr_node RSS %.0f MB before, %.0f MB after", before, after)
        answered = [g.header.stamp for g in gestures]
        self.assertNotIn(huge_stamp, answered, "the 8000x6000 frame was processed")
        self.assertEqual(answered, [s for s in stamps if s != huge_stamp], "every 640x480 frame answered once")
        self.assertLess(after, RSS_LIMIT_MB, "resident memory after one oversized frame")
        self.assertLess(after - before, 100.0, "the oversized frame left memory behind")


if __name__ == "__main__":
    rospy.init_node("oversized_frame_test")
    rostest.rosrun("urgr", "oversized_frame", OversizedFrameTest)
