#!/usr/bin/python3
"""recorder_node: the operator's label (set through ~gesture/~distance_m/~arm + the ~record service)
goes with every saved frame, the person box is the recognizer's (and, with the hand stage, the hand
proposal is its locator's, never a hand_box label); SIGKILL while recording leaves a
dataset whose every line names a readable image."""
import json
import os
import shutil
import signal
import unittest
import xmlrpc.client

import cv2
import numpy as np
import rosgraph
import rosnode
import rospy
import rostest
from sensor_msgs.msg import Image
from std_srvs.srv import SetBool

from urgr.msg import GestureStamped


class RecorderTest(unittest.TestCase):
    def setUp(self):
        self.folder = rospy.get_param("recorder/dataset")
        self.hand_stage = rospy.get_param("~hand_stage")
        self.answers = []
        rospy.Subscriber("urgr/gesture", GestureStamped, lambda m: self.answers.append(m.header.stamp), queue_size=100)
        self.images = rospy.Publisher("camera/image_raw", Image, queue_size=10)
        deadline = rospy.Time.now() + rospy.Duration(30)
        while self.images.get_num_connections() < 2 and rospy.Time.now() < deadline:
            rospy.sleep(0.1)
        self.assertEqual(self.images.get_num_connections(), 2, "urgr_node and the recorder subscribe")
        rospy.wait_for_service("recorder/record", 20)
        self.record = rospy.ServiceProxy("recorder/record", SetBool)

    def send(self, secs, value):
        msg = Image()
        msg.header.stamp = rospy.Time(secs)
        msg.height, msg.width, msg.encoding, msg.step = 48, 64, "bgr8", 64 * 3
        msg.data = np.full((48, 64, 3), value, np.uint8).tobytes()
        self.images.publish(msg)
        deadline = rospy.Time.now() + rospy.Duration(10)
        while msg.header.stamp not in self.answers and rospy.Time.now() < deadline:
            rospy.sleep(0.02)
        rospy.sleep(0.1)  # the recorder matches the answer to its copy of the frame

    def wait_for_records(self, count, timeout_s=10):
        deadline = rospy.Time.now() + rospy.Duration(timeout_s)
        while rospy.Time.now() < deadline:
            if os.path.exists(os.path.join(self.folder, "labels.jsonl")) and len([x for x in self.lines() if x]) >= count:
                return
            rospy.sleep(0.05)

    def lines(self):
        with open(os.path.join(self.folder, "labels.jsonl"), "rb") as f:
            return f.read().decode().split("\n")

    def test_records_labels_and_survives_sigkill(self):
        self.send(1, 10)  # not recording yet: not saved
        rospy.set_param("recorder/gesture", "thumbs_up")
        rospy.set_param("recorder/distance_m", 17.5)
        rospy.set_param("recorder/arm", "left")
        self.assertTrue(self.record(True).success)
        for i in range(5):
            self.send(2 + i, 20 * i)
        self.wait_for_records(5)  # a loaded machine may still be writing the last one
        self.assertTrue(self.record(False).success)
        self.send(20, 10)  # stopped: not saved
        records = [json.loads(line) for line in self.lines() if line]
        self.assertEqual(len(records), 5)
        for i, r in enumerate(records):
            self.assertEqual((r["gesture"], r["distance_m"], r["arm"], r["operator"]), ("thumbs_up", 17.5, "left", "rostest"))
            self.assertEqual(r["person_box"], [0, 0, 64, 48], "no detector: the whole frame is the user")
            if self.hand_stage:
                proposal = r["hand_proposal"]
                x, y, w, h = proposal["region"]
                self.assertTrue(w > 0 and h > 0 and x + w <= 64 and y + h <= 48, proposal)
                self.assertEqual(proposal["centre"], [x + w / 2.0, y + h / 2.0])
                self.assertTrue(0.0 < proposal["confidence"] <= 1.0, proposal)
                self.assertNotIn("hand_box", r, "a proposal is never written as the label")
            else:
                self.assertNotIn("hand_proposal", r, "no hand stage ran: there is nothing to propose")
            image = cv2.imread(os.path.join(self.folder, r["image"]))
            self.assertEqual(int(image[0, 0, 0]), 20 * i)

        # SIGKILL while frames are being written
        api = rosnode.get_api_uri(rosgraph.Master("/recorder_test"), "/recorder")
        pid = xmlrpc.client.ServerProxy(api).getPid("/recorder_test")[2]
        rospy.set_param("recorder/gesture", "stop")
        self.assertTrue(self.record(True).success)
        big = Image()
        big.height, big.width, big.encoding, big.step = 960, 1280, "bgr8", 1280 * 3
        noise = np.random.default_rng(1).integers(0, 256, (960, 1280, 3), dtype=np.uint8).tobytes()
        big.data = noise
        for i in range(15):
            big.header.stamp = rospy.Time(100 + i)
            self.images.publish(big)
            rospy.sleep(0.03)
        os.kill(pid, signal.SIGKILL)
        lines = self.lines()
        self.assertEqual(lines[-1], "", "the labels file ends with a complete line")
        for line in lines[:-1]:
            record = json.loads(line)
            self.assertIsNotNone(cv2.imread(os.path.join(self.folder, record["image"])), record["image"])
        self.assertGreaterEqual(len(lines) - 1, 5)

    def tearDown(self):
        shutil.rmtree(self.folder, ignore_errors=True)


if __name__ == "__main__":
    rospy.init_node("recorder_test")
    rostest.rosrun("urgr", "recorder_test", RecorderTest)
