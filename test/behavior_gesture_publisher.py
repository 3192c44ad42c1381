#!/usr/bin/python3
"""A stand-in recognizer process for the restart rostest: publishes one gesture on urgr/gesture at
10 Hz, with the distance and bearing of a user 30 m ahead of the odom origin, until it is killed.
  behavior_gesture_publisher.py GESTURE_NAME
"""
import sys

import rospy

from behavior_harness import GESTURES, Harness  # (beside this file: rostest runs it from here)


def main():
    args = rospy.myargv(sys.argv)
    if len(args) != 2 or args[1] not in GESTURES:
        sys.exit("usage: behavior_gesture_publisher.py {%s}" % "|".join(GESTURES))
    rospy.init_node("fake_recognizer")
    harness = Harness(user_xy=(30.0, 0.0))
    while not rospy.is_shutdown() and harness.odom is None:
        rospy.sleep(0.05)
    rate = rospy.Rate(10)
    while not rospy.is_shutdown():
        harness.publish(args[1])
        rate.sleep()


if __name__ == "__main__":
    main()
