#!/usr/bin/python3
"""urgr_node end to end: stamps carried through, odd images converted or refused, node survives; a
frame stamped at or before the newest processed one (a looped bag) or ahead of ROS time is never
processed, unless ROS time itself jumped back (sim time: rosbag play --clock --loop).

recognizer_graph.test runs on sim time: this test owns /clock (like rosbag play --clock), so it can
move ROS time back. Waits use the monotonic clock."""
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image

from urgr.msg import GestureStamped

CLOCK_START = 10000.0  # sim time at the start; every frame stamp below is before it unless noted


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


class SimClock:
    """Publishes /clock at 100 Hz: CLOCK_START + elapsed seconds, plus an offset that may jump back."""

    def __init__(self):
        self.pub = rospy.Publisher("/clock", Clock, queue_size=10)
        self.start = time.monotonic()
        self.offset = 0.0
        self.lock = threading.Lock()
        threading.Thread(target=self._run, daemon=True).start()

    def now(self):
        with self.lock:
            return CLOCK_START + self.offset + time.monotonic() - self.start

    def jump(self, seconds):
        with self.lock:
            self.offset += seconds

    def _run(self):
        while not rospy.is_shutdown():
            self.pub.publish(Clock(clock=rospy.Time.from_sec(self.now())))
            time.sleep(0.01)


class RecognizerGraphTest(unittest.TestCase):
    clock = None
    next_secs = 100  # stamps grow across the tests: urgr_node never processes a stamp twice

    @classmethod
    def setUpClass(cls):
        cls.clock = SimClock()

    def setUp(self):
        self.received = []
        self.sub = rospy.Subscriber("urgr/gesture", GestureStamped, self.received.append, queue_size=100)
        self.pub = rospy.Publisher("camera/image_raw", Image, queue_size=1, latch=False)
        deadline = time.monotonic() + 30
        while (self.pub.get_num_connections() == 0 or self.sub.get_num_connections() == 0) and time.monotonic() < deadline:
            time.sleep(0.1)
        self.assertGreater(self.pub.get_num_connections(), 0, "urgr_node never subscribed to camera/image_raw")

    def stamps(self, n):
        first = RecognizerGraphTest.next_secs
        RecognizerGraphTest.next_secs += n + 10
        return list(range(first, first + n))

    def send(self, msg, wait=5.0):
        """Publishes one frame and waits until the node answered it (queue of one), or `wait` s."""
        before = self.answers(msg.header.stamp.secs)
        self.pub.publish(msg)
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline:
            if self.answers(msg.header.stamp.secs) > before:
                return True
            time.sleep(0.05)
        return False

    def frame(self, secs):
        return make_image(rospy.Time(secs), "bgr8", 64, 48, 3)

    def answers(self, secs):
        return [g.header.stamp.secs for g in self.received].count(secs)

    def test_stamps_and_bad_input(self):
        s = self.stamps(9)
        cases = [  # (stamp secs, encoding, width, height, channels, dtype, expect a GestureStamped)
            (s[0], "bgr8", 160, 120, 3, np.uint8, True),
            (s[1], "rgb8", 160, 120, 3, np.uint8, True),
            (s[2], "mono8", 160, 120, 1, np.uint8, True),
            (s[3], "bgra8", 160, 120, 4, np.uint8, True),
            (s[4], "16UC1", 160, 120, 1, np.uint16, False),
            (s[5], "32FC1", 160, 120, 1, np.float32, False),
            (s[6], "bgr8", 0, 0, 3, np.uint8, False),
            (s[7], "bgr8", 1, 1, 3, np.uint8, False),
            (s[8], "bgr8", 160, 120, 3, np.uint8, True),  # a good frame after the bad ones
        ]
        for secs, encoding, width, height, channels, dtype, expected in cases:
            answered = self.send(make_image(rospy.Time(secs), encoding, width, height, channels, dtype),
                                 5.0 if expected else 2.0)
            self.assertEqual(answered, expected, "%s %dx%d: expected %s" % (encoding, width, height,
                                                                         "a gesture" if expected else "no gesture"))
        stamps = [g.header.stamp.secs for g in self.received]
        self.assertEqual(stamps, [c[0] for c in cases if c[-1]], "one GestureStamped per good frame, no repeats")
        for g in self.received:
            self.assertEqual(g.header.frame_id, "test_camera")
            self.assertTrue(g.user_found)
            self.assertEqual(g.user_id, 0, "no detector: the whole frame is the one user, on every frame")
            self.assertEqual(len(g.probabilities), 6)
            self.assertAlmostEqual(sum(g.probabilities), 1.0, places=4)
            self.assertEqual(g.gesture, int(np.argmax(g.probabilities)))
            self.assertTrue(g.enhanced, "a 160x120 user is far enough for HQ-Net")
            self.assertEqual(g.persons, 1)
            # Whether the hand stage ran, and where: inside the 160x120 image.
            hand_stage = bool(rospy.get_param("urgr/hand_locator_model", ""))
            self.assertEqual(g.hand_located, hand_stage)
            roi = g.hand_roi
            if hand_stage:
                self.assertTrue(roi.width > 0 and roi.height > 0, roi)
                self.assertLessEqual(roi.x_offset + roi.width, 160)
                self.assertLessEqual(roi.y_offset + roi.height, 120)
                self.assertTrue(0.0 < g.hand_confidence <= 1.0, g.hand_confidence)
            else:
                self.assertEqual((roi.width, roi.height, g.hand_confidence), (0, 0, 0.0))

    def test_same_stamp_is_not_processed_twice(self):
        secs = self.stamps(1)[0]
        self.assertTrue(self.send(self.frame(secs)))
        self.send(self.frame(secs), 1.0)
        time.sleep(0.5)
        self.assertEqual(self.answers(secs), 1)

    def test_looped_stamps_are_not_processed_again(self):
        s = self.stamps(4)
        for secs in s[:3]:  # the first pass
            self.assertTrue(self.send(self.frame(secs)), "frame %d of the first pass" % secs)
        for secs in s[:3]:  # the bag loops without --clock: the same stamps again, ROS time goes on
            self.assertFalse(self.send(self.frame(secs), 1.0), "frame %d processed again after the loop" % secs)
        self.assertTrue(self.send(self.frame(s[3])), "a stamp past the newest one is processed")
        self.assertEqual([self.answers(secs) for secs in s], [1, 1, 1, 1])

    def test_frame_from_the_future_is_not_processed_and_blocks_nothing(self):
        future = int(self.clock.now() + 3600)
        self.assertFalse(self.send(self.frame(future), 1.5), "a frame stamped 1 h ahead of ROS time was processed")
        secs = self.stamps(1)[0]
        self.assertTrue(self.send(self.frame(secs)), "the future frame must not hold back the live ones")

    def test_ros_time_jumping_back_starts_a_new_timeline(self):
        s = self.stamps(3)
        for secs in s:
            self.assertTrue(self.send(self.frame(secs)))
        self.assertFalse(self.send(self.frame(s[0]), 1.0), "no jump yet: an old stamp is refused")
        # rosbag play --clock --loop: ROS time back to the bag's start, the same stamps again.
        self.clock.jump(-3.0)
        time.sleep(0.3)  # urgr_node's ROS time follows /clock
        for secs in s:
            self.assertTrue(self.send(self.frame(secs)), "frame %d of the new timeline" % secs)
        self.assertEqual([self.answers(secs) for secs in s], [2, 2, 2], "each pass processed once")
        self.assertFalse(self.send(self.frame(s[1]), 1.0), "within the new pass, nothing twice")


if __name__ == "__main__":
    rospy.init_node("recognizer_graph_test")
    rostest.rosrun("urgr", "recognizer_graph", RecognizerGraphTest)
