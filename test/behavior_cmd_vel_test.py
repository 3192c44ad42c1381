#!/usr/bin/python3
"""behavior_node with robot_adapter:=cmd_vel: a pointing gesture streams a sideways Twist on cmd_vel
(and no high_cmd exists), the simulated robot moves by it, silence stops it; the behaviour's
parameters are on the parameter server, with the launch overrides, as `rosparam get` shows them."""
import os
import sys
import time
import unittest

import rospy
import rostest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from behavior_harness import Harness, load_behavior_config, twist_moves  # noqa: E402

CONFIG = load_behavior_config()


class CmdVelAdapterTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.h = Harness()
        cls.h.wait_ready()

    def test_parameters_are_on_the_parameter_server(self):
        self.assertEqual(rospy.get_param("/behavior_node/robot/adapter"), "cmd_vel")
        self.assertEqual(rospy.get_param("/behavior_node/rate_hz"), 40.0, "the launch override")
        self.assertIs(rospy.get_param("/behavior_node/start_enabled"), True)
        self.assertEqual(rospy.get_param("/behavior_node/gestures/pointing/speed_mps"),
                         CONFIG["gestures"]["pointing"]["speed_mps"], "the YAML loaded by behavior.launch")
        self.assertEqual(rospy.get_param("/behavior_node/robot/cmd_vel/max_vy_mps"),
                         CONFIG["robot"]["cmd_vel"]["max_vy_mps"])
        # The node streams at the rate the parameter server holds.
        start = time.monotonic()
        time.sleep(2.0)
        _, twists = self.h.commands_since(start)
        self.assertGreater(len(twists), 2.0 * 40 * 0.75)
        self.assertLess(len(twists), 2.0 * 40 * 1.25)

    def test_only_cmd_vel_is_published(self):
        topics = [name for name, _ in rospy.get_published_topics()]
        self.assertIn("/cmd_vel", topics)
        self.assertNotIn("/high_cmd", topics, "the cmd_vel adapter publishes no HighCmd")

    def test_pointing_streams_a_sideways_twist_and_silence_stops_it(self):
        speed = CONFIG["gestures"]["pointing"]["speed_mps"]
        _, y0, _ = self.h.pose()
        start = time.monotonic()

        def stepping():
            _, twists = self.h.commands_since(start)
            return any(abs(t.linear.y - speed) < 1e-6 for t in twists)

        # The user's right arm: the robot's left (+y).
        self.assertTrue(self.h.hold("pointing", 3.0, arm="right", until=stepping), "no sideways Twist on cmd_vel")
        _, twists = self.h.commands_since(start)
        moving = [t for t in twists if twist_moves(t)]
        self.assertTrue(all(t.linear.x == 0.0 and t.angular.z == 0.0 for t in moving), "a side step only")
        self.assertTrue(self.h.wait(3.0, until=lambda: self.h.pose()[1] > y0 + 0.05),
                        "the simulated robot did not move left on cmd_vel")
        # Silence: the gesture timeout stops the stream's velocity.
        self.h.wait(CONFIG["gesture_timeout_s"] + 0.5)
        later = time.monotonic()
        self.h.wait(0.5)
        _, twists = self.h.commands_since(later)
        self.assertGreater(len(twists), 0)
        self.assertFalse(any(twist_moves(t) for t in twists), "cmd_vel still moves after the gesture timeout")


if __name__ == "__main__":
    rospy.init_node("behavior_cmd_vel_test")
    rostest.rosrun("urgr", "behavior_cmd_vel", CmdVelAdapterTest)
