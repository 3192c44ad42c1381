#!/usr/bin/python3
"""Shared by the behaviour rostests: plays a user in front of the simulated Go1.

The user stands at a fixed point of the odom frame; every published GestureStamped carries the
distance and bearing of that point as seen from the robot's current odometry, so an approach really
closes in. Received messages are time-stamped with time.monotonic() on arrival.
"""
import math
import os
import threading
import time

import rospy
import yaml
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from std_msgs.msg import Bool
from urgr.msg import BehaviorState, GestureStamped, HighCmd, HighState

GESTURES = ["none", "pointing", "thumbs_down", "thumbs_up", "stop", "beckoning"]
PACKAGE_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def load_behavior_config():
    """The shipped config/behavior.yaml, which the test launch files give behavior_node."""
    with open(os.path.join(PACKAGE_DIR, "config", "behavior.yaml")) as f:
        return yaml.safe_load(f)


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


# A Go1-like head camera for Harness.low_camera: 0.4 m above the ground, level, 640x480 at 68 deg
# horizontal field of view, reading the range from the box height of a 1.7 m person (as urgr_node does
# with its default person_height_m).
LOW_CAMERA_HEIGHT_M = 0.4
LOW_CAMERA_FY = 320.0 / math.tan(math.radians(34.0))
LOW_CAMERA_CY = 239.5
PERSON_HEIGHT_M = 1.7


def low_camera_reading(distance):
    """(range from the box height, whether it is only an upper bound) of a standing person `distance`
    metres from the low camera: nearer than ~2.5 m their head leaves the image, the box is cut at its
    top edge and the range from it reads farther than they are."""
    head_row = LOW_CAMERA_CY - LOW_CAMERA_FY * (PERSON_HEIGHT_M - LOW_CAMERA_HEIGHT_M) / distance
    feet_row = LOW_CAMERA_CY + LOW_CAMERA_FY * LOW_CAMERA_HEIGHT_M / distance
    top, bottom = max(0.0, head_row), min(480.0, feet_row)
    cut = head_row <= 1.0 or feet_row >= 479.0
    return LOW_CAMERA_FY * PERSON_HEIGHT_M / (bottom - top), cut


def gesture_message(name, confidence=0.95, arm="", distance=float("nan"), bearing=float("nan"), user_id=0,
                    distance_is_upper_bound=False):
    msg = GestureStamped()
    msg.header.stamp = rospy.Time.now()
    msg.header.frame_id = "camera"
    msg.gesture = GESTURES.index(name)
    msg.gesture_name = name
    msg.confidence = confidence
    msg.probabilities = [(1.0 - confidence) / 5.0] * 6
    msg.probabilities[msg.gesture] = confidence
    msg.user_found = True
    msg.user_id = user_id
    msg.detection_score = 0.9
    msg.arm = arm
    msg.distance = distance
    msg.distance_is_upper_bound = distance_is_upper_bound
    msg.bearing = bearing
    msg.persons = 1
    return msg


class Harness:
    def __init__(self, user_xy=(10.0, 0.0)):
        self.lock = threading.Lock()
        self.user_xy = user_xy
        self.low_camera = False  # publish the range as a low head camera's box height gives it
        self.odom = None
        self.high_state = None
        self.state = None
        self.high_cmds = []   # (monotonic time, HighCmd)
        self.cmd_vels = []    # (monotonic time, Twist)
        self.states = []      # (monotonic time, BehaviorState)
        self.last_publish = None
        self.gesture_pub = rospy.Publisher("urgr/gesture", GestureStamped, queue_size=30)
        self.estop_pub = rospy.Publisher("behavior/estop", Bool, queue_size=1, latch=True)
        rospy.Subscriber("odom", Odometry, self._on_odom, queue_size=10)
        rospy.Subscriber("high_state", HighState, self._on_high_state, queue_size=10)
        rospy.Subscriber("high_cmd", HighCmd, self._on_high_cmd, queue_size=100)
        rospy.Subscriber("cmd_vel", Twist, self._on_cmd_vel, queue_size=100)
        rospy.Subscriber("behavior/state", BehaviorState, self._on_state, queue_size=100)

    # ------------------------------------------------------------------ callbacks
    def _on_odom(self, msg):
        with self.lock:
            self.odom = msg

    def _on_high_state(self, msg):
        with self.lock:
            self.high_state = msg

    def _on_high_cmd(self, msg):
        with self.lock:
            self.high_cmds.append((time.monotonic(), msg))

    def _on_cmd_vel(self, msg):
        with self.lock:
            self.cmd_vels.append((time.monotonic(), msg))

    def _on_state(self, msg):
        with self.lock:
            self.state = msg
            self.states.append((time.monotonic(), msg))

    # ------------------------------------------------------------------ helpers
    def wait_ready(self, timeout=30.0):
        """Until the simulator, the behaviour node and our gesture subscriber are all connected."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not rospy.is_shutdown():
            with self.lock:
                ready = self.odom is not None and self.state is not None and self.high_state is not None
            if ready and self.gesture_pub.get_num_connections() > 0:
                time.sleep(0.5)  # let the first messages of every stream arrive
                return
            time.sleep(0.05)
        raise AssertionError("behavior_node / go1_sim did not come up within %.0f s" % timeout)

    def pose(self):
        with self.lock:
            p = self.odom.pose.pose
            return p.position.x, p.position.y, yaw_of(p.orientation)

    def speed(self):
        with self.lock:
            t = self.odom.twist.twist
            return math.hypot(t.linear.x, t.linear.y), abs(t.angular.z)

    def user_geometry(self):
        """Distance and REP-103 bearing (positive = to the robot's left) of the user."""
        x, y, yaw = self.pose()
        dx, dy = self.user_xy[0] - x, self.user_xy[1] - y
        bearing = math.atan2(dy, dx) - yaw
        return math.hypot(dx, dy), math.atan2(math.sin(bearing), math.cos(bearing))

    def state_name(self):
        with self.lock:
            return self.state.state if self.state else ""

    def publish(self, name, confidence=0.95, arm="", user_id=0):
        distance, bearing = self.user_geometry()
        upper_bound = False
        if self.low_camera:
            distance, upper_bound = low_camera_reading(distance)
        self.gesture_pub.publish(gesture_message(name, confidence, arm, distance, bearing, user_id, upper_bound))
        self.last_publish = time.monotonic()

    def hold(self, name, seconds, rate=10.0, confidence=0.95, arm="", until=None, user_id=0):
        """Publishes a gesture at `rate` for `seconds`, or until until() is true. Returns until()'s last value."""
        deadline = time.monotonic() + seconds
        period = 1.0 / rate
        next_time = time.monotonic()
        while time.monotonic() < deadline and not rospy.is_shutdown():
            self.publish(name, confidence, arm, user_id)
            if until is not None and until():
                return True
            next_time += period
            time.sleep(max(0.0, next_time - time.monotonic()))
        return until() if until is not None else None

    def wait(self, seconds, until=None):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and not rospy.is_shutdown():
            if until is not None and until():
                return True
            time.sleep(0.02)
        return until() if until is not None else None

    def commands_since(self, start):
        with self.lock:
            return [m for t, m in self.high_cmds if t >= start], [m for t, m in self.cmd_vels if t >= start]

    def states_since(self, start):
        with self.lock:
            return [m.state for t, m in self.states if t >= start]


def high_cmd_moves(msg):
    return msg.velocity[0] != 0.0 or msg.velocity[1] != 0.0 or msg.yawSpeed != 0.0


def twist_moves(msg):
    return msg.linear.x != 0.0 or msg.linear.y != 0.0 or msg.angular.z != 0.0
