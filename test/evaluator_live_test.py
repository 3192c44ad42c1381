#!/usr/bin/python3
"""evaluator_node against urgr_node: frames whose classification the test decides (colour classifier,
test/tools/make_colour_classifier.py), each with a GestureLabel of the same stamp; one label whose
frame is never sent (dropped) and one frame without label. The report must hold exactly that."""
import json
import os
import sys
import unittest

import numpy as np
import rospy
import rostest
from sensor_msgs.msg import Image
from std_srvs.srv import Trigger

from urgr.msg import GestureLabel, GestureStamped

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "tools"))
import make_colour_classifier as colour  # noqa: E402

GESTURES = ["none", "pointing", "thumbs_down", "thumbs_up", "stop", "beckoning"]
# (true gesture, colour shown = the answer, distance m)
FRAMES = [("stop", "stop", 3.0), ("stop", "pointing", 4.0), ("beckoning", "beckoning", 12.0),
          ("thumbs_up", "thumbs_up", 22.0), ("none", "stop", 22.5), ("pointing", "pointing", 26.0)]


class EvaluatorLiveTest(unittest.TestCase):
    def setUp(self):
        self.answers = []
        rospy.Subscriber("urgr/gesture", GestureStamped, lambda m: self.answers.append(m.header.stamp), queue_size=100)
        self.images = rospy.Publisher("camera/image_raw", Image, queue_size=10)
        self.labels = rospy.Publisher("urgr/label", GestureLabel, queue_size=100)
        deadline = rospy.Time.now() + rospy.Duration(30)
        while rospy.Time.now() < deadline and (self.images.get_num_connections() == 0 or
                                               self.labels.get_num_connections() == 0):
            rospy.sleep(0.1)
        self.assertGreater(self.labels.get_num_connections(), 0, "the evaluator never subscribed to urgr/label")
        rospy.sleep(0.5)

    def label(self, stamp, gesture, distance):
        msg = GestureLabel()
        msg.header.stamp = stamp
        msg.gesture = GESTURES.index(gesture)
        msg.gesture_name = gesture
        msg.distance = distance
        self.labels.publish(msg)

    def frame(self, stamp, shown):
        msg = Image()
        msg.header.stamp = stamp
        msg.header.frame_id = "camera_optical_frame"
        msg.height, msg.width, msg.encoding, msg.step = 48, 64, "bgr8", 64 * 3
        msg.data = np.full((48, 64, 3), colour.bgr255(shown), np.uint8).tobytes()
        self.images.publish(msg)
        deadline = rospy.Time.now() + rospy.Duration(10)
        while stamp not in self.answers and rospy.Time.now() < deadline:
            rospy.sleep(0.05)
        self.assertIn(stamp, self.answers, "urgr_node did not answer the frame at %s" % stamp.to_sec())

    def test_report_counts_matches_drops_and_unlabelled(self):
        self.label(rospy.Time(10), "thumbs_down", 8.0)  # its frame never comes: dropped
        for i, (truth, shown, distance) in enumerate(FRAMES):
            stamp = rospy.Time(20 + i)
            self.label(stamp, truth, distance)
            self.frame(stamp, shown)
        self.frame(rospy.Time(40), "stop")  # an answer nobody labelled
        rospy.sleep(1.5)  # past the match window of the last frames
        rospy.wait_for_service("evaluator/write_report", 10)
        reply = rospy.ServiceProxy("evaluator/write_report", Trigger)()
        self.assertTrue(reply.success, reply.message)
        with open(os.path.join(rospy.get_param("evaluator/report_dir"), "report.json")) as f:
            report = json.load(f)
        expected = [[0] * 6 for _ in GESTURES]
        for truth, shown, _ in FRAMES:
            expected[GESTURES.index(truth)][GESTURES.index(shown)] += 1
        self.assertEqual(report["confusion"], expected)
        self.assertEqual(report["frames"]["processed"], len(FRAMES))
        self.assertEqual(report["frames"]["dropped"], 1)
        self.assertEqual(report["frames"]["unlabelled"], 1)
        self.assertEqual(report["run"]["mode"], "live")
        by_bin = {b["bin"]: b for b in report["per_bin"]}
        self.assertEqual(by_bin["2-5"]["accuracy"], 0.5)
        self.assertEqual(by_bin["5-10"]["dropped"], 1)
        self.assertEqual(by_bin["5-10"]["frames"], 0)
        self.assertEqual(by_bin["20-25"]["accuracy"], 0.5)
        self.assertEqual(by_bin["25-28"]["accuracy"], 1.0)
        self.assertIn("classify", report["latency_ms"])
        # No detector: the whole frame is the one user, identity 0, on every matched frame.
        self.assertEqual(report["run"]["user_identities"], {"frames_with_user": len(FRAMES), "distinct": 1, "changes": 0})


if __name__ == "__main__":
    rospy.init_node("evaluator_live_test")
    rostest.rosrun("urgr", "evaluator_live", EvaluatorLiveTest)
