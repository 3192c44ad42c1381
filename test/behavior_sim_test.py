#!/usr/bin/python3
"""behavior_node driving go1_sim_node: each gesture's behaviour, flicker, watchdog, recognizer restart.

Run by the behavior_*.test launch files with the scenario name as first argument:
  beckoning | pointing | thumbs_down | tilt_and_stop | flicker | watchdog | restart | safety |
  disabled_start | low_camera | bad_inputs
"""
import math
import os
import random
import signal
import subprocess
import sys
import time
import unittest

import rospy
import rostest
from std_srvs.srv import SetBool
from urgr.msg import GestureStamped

from behavior_harness import (GESTURES, Harness, gesture_message, high_cmd_moves,
                              load_behavior_config, twist_moves)

CONFIG = load_behavior_config()
STANDOFF = CONFIG["gestures"]["beckoning"]["standoff_m"]
THRESHOLD = CONFIG["recognition"]["confidence_threshold"]
TIMEOUT = CONFIG["gesture_timeout_s"]
PERIOD = 1.0 / CONFIG["rate_hz"]
SIDE_STEP_S = CONFIG["gestures"]["pointing"]["duration_s"]
SIDE_SPEED = CONFIG["gestures"]["pointing"]["speed_mps"]
PITCH = CONFIG["gestures"]["thumbs_up"]["pitch_rad"]
TILT_S = CONFIG["gestures"]["thumbs_up"]["hold_s"]
STAND_UP_S = CONFIG["posture"]["stand_up_time_s"]
LIE_DOWN_S = CONFIG["posture"]["lie_down_time_s"]


class SimTestCase(unittest.TestCase):
    user_xy = (10.0, 0.0)

    def setUp(self):
        self.h = Harness(self.user_xy)
        self.h.wait_ready()

    def assert_still(self, seconds, what):
        """Nothing moves for `seconds`: no velocity on high_cmd / cmd_vel, no odometry change."""
        start = time.monotonic()
        x0, y0, yaw0 = self.h.pose()
        self.h.wait(seconds)
        high_cmds, twists = self.h.commands_since(start)
        self.assertGreater(len(high_cmds), 0.5 * seconds / PERIOD, "high_cmd is not streamed")
        self.assertFalse(any(high_cmd_moves(m) for m in high_cmds), what + ": high_cmd carried a velocity")
        self.assertFalse(any(twist_moves(m) for m in twists), what + ": cmd_vel carried a velocity")
        x, y, yaw = self.h.pose()
        self.assertLess(math.hypot(x - x0, y - y0), 0.01, what + ": the robot moved")
        self.assertLess(abs(yaw - yaw0), 0.01, what + ": the robot turned")


class Beckoning(SimTestCase):
    user_xy = (10.0, 1.5)  # ahead and a little to the left: the robot must also turn

    def test_approaches_and_stops_at_standoff(self):
        reached = self.h.hold("beckoning", 40.0,
                              until=lambda: self.h.state_name() == "standing" and self.h.pose()[0] > 1.0)
        self.assertTrue(reached, "the approach did not finish; state %s" % self.h.state_name())
        self.h.hold("beckoning", 1.5)  # still beckoning: no retrigger, the robot settles
        distance, bearing = self.h.user_geometry()
        rospy.loginfo("beckoning: stopped at %.2f m from the user (standoff %.2f), bearing %.3f rad",
                      distance, STANDOFF, bearing)
        self.assertLess(distance, STANDOFF + 0.05)
        self.assertGreater(distance, STANDOFF - 0.5, "overshot into the user")
        self.assertLess(abs(bearing), 0.15, "the user is not centred")
        self.assertLess(self.h.speed()[0], 0.02)
        self.h.hold("beckoning", 2.0)
        distance_after, _ = self.h.user_geometry()
        self.assertAlmostEqual(distance_after, distance, delta=0.02, msg="moved again while beckoning held")


class LowCamera(SimTestCase):
    """A head camera 0.4 m high cuts a standing user's head off from ~2.5 m in: the range read from the
    box height then stops falling (it reads ~2.2 m at 1.5 m, ~1.9 m at 1 m). Walking to the 2 m standoff
    on that reading would carry the robot to ~1 m of the person; urgr_node flags such a range as an
    upper bound and behavior_node ends the approach on it."""
    user_xy = (8.0, 0.0)

    def test_an_approach_on_a_low_camera_stops_where_the_user_leaves_the_image(self):
        self.h.low_camera = True
        reached = self.h.hold("beckoning", 40.0,
                              until=lambda: self.h.state_name() == "standing" and self.h.pose()[0] > 1.0)
        self.assertTrue(reached, "the approach did not finish; state %s" % self.h.state_name())
        self.h.hold("none", 1.0)
        distance, _ = self.h.user_geometry()
        rospy.loginfo("low camera: stopped at %.2f m from the user (standoff %.2f)", distance, STANDOFF)
        self.assertGreaterEqual(distance, STANDOFF, "walked inside the standoff on a range that was an upper bound")
        self.assertLess(distance, 3.0, "stopped before the user's box was cut")
        with self.h.lock:
            cause = self.h.state.cause
        self.assertIn("nearer than", cause)
        self.h.hold("beckoning", 2.0)
        self.assert_still(1.0, "beckoning again with the user cut by the image's edge")


class Pointing(SimTestCase):
    def side_step(self, arm):
        x0, y0, _ = self.h.pose()
        self.h.hold("pointing", SIDE_STEP_S + 1.5, arm=arm)
        self.h.hold("none", 0.6)  # release
        x, y, _ = self.h.pose()
        return x - x0, y - y0

    def test_moves_toward_the_pointed_side(self):
        # The user's left is the robot's right (-y): the user faces the robot.
        dx, dy = self.side_step("left")
        rospy.loginfo("pointing with the user's left arm: dx %.3f dy %.3f m", dx, dy)
        self.assertLess(dy, -0.5 * SIDE_SPEED * SIDE_STEP_S)
        self.assertLess(abs(dx), 0.05)
        dx, dy = self.side_step("right")
        rospy.loginfo("pointing with the user's right arm: dx %.3f dy %.3f m", dx, dy)
        self.assertGreater(dy, 0.5 * SIDE_SPEED * SIDE_STEP_S)
        self.assertLess(abs(dx), 0.05)


class ThumbsDown(SimTestCase):
    def test_lies_down_then_stands_up_before_moving(self):
        self.h.hold("thumbs_down", 1.0)
        lying = self.h.hold("none", LIE_DOWN_S + 2.0, until=lambda: self.h.state_name() == "lying")
        self.assertTrue(lying, "behaviour state is %s" % self.h.state_name())
        self.assertEqual(self.h.high_state.mode, 5)
        self.assertLess(self.h.high_state.bodyHeight, 0.12, "the simulated robot is not lying")

        # Lying: a stop does nothing, and the robot stays down until a motion gesture.
        self.h.hold("stop", 1.0)
        self.assertEqual(self.h.state_name(), "lying")

        # Beckoning while lying: mode 6 with zero velocity first, and no motion until stood up.
        start = time.monotonic()
        x0, _, _ = self.h.pose()
        standing_up = self.h.hold("beckoning", 2.0, until=lambda: self.h.state_name() == "standing_up")
        self.assertTrue(standing_up)
        stood_up = self.h.hold("beckoning", STAND_UP_S + 1.0, until=lambda: self.h.state_name() == "approach")
        self.assertTrue(stood_up, "state %s" % self.h.state_name())
        t_motion = time.monotonic()
        high_cmds, _ = self.h.commands_since(start)
        before = [m for m in high_cmds if m.mode != 2]
        self.assertTrue(any(m.mode == 6 for m in before), "no stand-up (mode 6) streamed")
        self.assertFalse(any(high_cmd_moves(m) for m in before), "velocity before the stand-up finished")
        self.assertLess(abs(self.h.pose()[0] - x0), 0.01, "moved before standing up")
        self.assertLess(t_motion - start, STAND_UP_S + 1.0)
        self.h.hold("beckoning", 2.0)
        self.assertGreater(self.h.pose()[0] - x0, 0.3, "did not walk after standing up")


class TiltAndStop(SimTestCase):
    user_xy = (20.0, 0.0)

    def test_thumbs_up_tilts_for_its_hold_time(self):
        self.h.hold("thumbs_up", 1.5)
        self.assertEqual(self.h.state_name(), "tilt")
        self.assertEqual(self.h.high_state.mode, 1)
        self.assertAlmostEqual(self.h.high_state.imu.rpy[1], PITCH, delta=0.02)
        self.h.hold("none", TILT_S + 0.5)
        self.assertEqual(self.h.state_name(), "standing")
        self.assertAlmostEqual(self.h.high_state.imu.rpy[1], 0.0, delta=0.02)

    def test_an_approach_ends_when_the_user_becomes_someone_else(self):
        self.h.hold("beckoning", 2.0, user_id=1)
        self.assertEqual(self.h.state_name(), "approach")
        # The recognizer's user is now identity 2 (a handover, or user 1 lost and someone else found):
        # the robot stops rather than turning toward them.
        ended = self.h.hold("none", 1.0, user_id=2, until=lambda: self.h.state_name() == "standing")
        self.assertTrue(ended, "still %s after the user changed" % self.h.state_name())
        self.h.hold("none", 1.0, user_id=2)
        self.assert_still(1.0, "after the user changed")

    def test_stop_halts_an_approach(self):
        self.h.hold("beckoning", 2.0)
        self.assertEqual(self.h.state_name(), "approach")
        halted = self.h.hold("stop", 1.0, until=lambda: self.h.state_name() == "standing")
        self.assertTrue(halted)
        self.h.hold("none", 1.5)
        self.assert_still(1.0, "after stop")


class Flicker(SimTestCase):
    def test_random_gestures_at_30_hz_do_nothing(self):
        # Flicker: a different random gesture on every frame, as a recognizer that cannot decide.
        rng = random.Random(42)
        start = time.monotonic()
        x0, y0, yaw0 = self.h.pose()
        previous = None
        period = 1.0 / 30.0
        next_time = time.monotonic()
        for _ in range(int(6.0 / period)):
            name = rng.choice([g for g in GESTURES if g != previous])
            previous = name
            self.h.publish(name, confidence=rng.uniform(THRESHOLD, 1.0), arm=rng.choice(["left", "right", ""]))
            next_time += period
            time.sleep(max(0.0, next_time - time.monotonic()))
        self.h.wait(0.5)
        high_cmds, twists = self.h.commands_since(start)
        self.assertFalse(any(high_cmd_moves(m) for m in high_cmds))
        self.assertFalse(any(twist_moves(m) for m in twists))
        self.assertEqual(set(self.h.states_since(start)), {"standing"})
        x, y, yaw = self.h.pose()
        self.assertLess(math.hypot(x - x0, y - y0), 0.01)
        self.assertLess(abs(yaw - yaw0), 0.01)

    def test_confidence_just_under_threshold_does_nothing(self):
        start = time.monotonic()
        for name in ("beckoning", "pointing", "thumbs_down", "thumbs_up"):
            self.h.hold(name, 1.5, rate=30.0, confidence=THRESHOLD - 0.01, arm="left")
        self.assertEqual(set(self.h.states_since(start)), {"standing"})
        self.assert_still(0.5, "under-threshold gestures")


class Watchdog(SimTestCase):
    user_xy = (30.0, 0.0)

    def time_to_zero(self, samples, moves, since):
        for t, msg in samples:
            if t >= since and not moves(msg):
                return t - since
        return float("inf")

    def test_silence_mid_walk_stops_within_timeout_plus_one_period(self):
        walking = self.h.hold("beckoning", 5.0, until=lambda: self.h.speed()[0] > 0.4)
        self.assertTrue(walking, "never walked")
        self.h.hold("beckoning", 0.5)
        t_last = self.h.last_publish
        self.h.wait(TIMEOUT + 1.5)
        with self.h.lock:
            high_cmds = list(self.h.high_cmds)
            twists = list(self.h.cmd_vels)
        latency_high_cmd = self.time_to_zero(high_cmds, high_cmd_moves, t_last)
        latency_cmd_vel = self.time_to_zero(twists, twist_moves, t_last)
        limit = TIMEOUT + PERIOD
        print("WATCHDOG LATENCY: last gesture -> zero velocity: high_cmd %.3f s, cmd_vel %.3f s "
              "(limit timeout %.2f + one period %.3f = %.3f s)"
              % (latency_high_cmd, latency_cmd_vel, TIMEOUT, PERIOD, limit))
        rospy.loginfo("watchdog latency high_cmd %.3f s cmd_vel %.3f s", latency_high_cmd, latency_cmd_vel)
        self.assertGreaterEqual(latency_high_cmd, TIMEOUT - 0.05, "stopped before the timeout: not the watchdog")
        self.assertLessEqual(latency_high_cmd, limit)
        self.assertLessEqual(latency_cmd_vel, limit)
        # Everything after the first zero stays zero, and the simulated robot comes to rest.
        self.assertFalse(any(high_cmd_moves(m) for t, m in high_cmds if t > t_last + limit))
        self.assertLess(self.h.speed()[0], 0.02)


class Restart(SimTestCase):
    """The recognizer is a separate process here (behavior_gesture_publisher.py), killed and restarted."""
    user_xy = (30.0, 0.0)

    def start_publisher(self, gesture):
        script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "behavior_gesture_publisher.py")
        return subprocess.Popen(["/usr/bin/python3", script, gesture, "__name:=fake_recognizer"])

    def test_kill_stops_and_restart_needs_a_new_stable_gesture(self):
        publisher = self.start_publisher("beckoning")
        try:
            walking = self.h.wait(15.0, until=lambda: self.h.speed()[0] > 0.4)
            self.assertTrue(walking, "never walked")
            publisher.send_signal(signal.SIGKILL)
            publisher.wait(5)
            t_kill = time.monotonic()
            stopped = self.h.wait(TIMEOUT + 2.0, until=lambda: self.h.speed()[0] < 0.01)
            self.assertTrue(stopped, "the robot kept walking after the recognizer died")
            rospy.loginfo("robot at rest %.2f s after the recognizer was killed", time.monotonic() - t_kill)
            self.assertNotEqual(self.h.state_name(), "approach")

            # Restarted, it sees no gesture: the old approach must not resume.
            publisher = self.start_publisher("none")
            self.h.wait(1.0)
            self.assert_still(2.0, "recognizer restarted with no gesture")
            publisher.send_signal(signal.SIGINT)
            publisher.wait(5)

            # A new stable gesture moves it again.
            publisher = self.start_publisher("beckoning")
            moving = self.h.wait(10.0, until=lambda: self.h.speed()[0] > 0.2)
            self.assertTrue(moving, "a new stable beckoning did not move the robot")
        finally:
            if publisher.poll() is None:
                publisher.send_signal(signal.SIGINT)
                publisher.wait(5)


def enable(on):
    rospy.wait_for_service("behavior/enable", 10.0)
    return rospy.ServiceProxy("behavior/enable", SetBool)(on)


class Safety(SimTestCase):
    user_xy = (30.0, 0.0)

    def walk(self):
        self.h.hold("none", 0.5)  # release whatever the previous test left held
        walking = self.h.hold("beckoning", 5.0, until=lambda: self.h.speed()[0] > 0.4)
        self.assertTrue(walking, "never walked; state %s" % self.h.state_name())

    def test_bad_message_faults_into_a_streamed_stop(self):
        self.walk()
        bad = GestureStamped()
        bad.gesture = 9  # no such gesture
        bad.confidence = 0.99
        self.h.gesture_pub.publish(bad)
        faulted = self.h.wait(1.0, until=lambda: self.h.state_name() == "fault")
        self.assertTrue(faulted, "state %s" % self.h.state_name())
        self.assertIn("'gesture' = 9", self.h.state.cause)
        self.h.wait(0.1)
        # Still streaming, and every command is a stop, even though good gestures keep coming.
        start = time.monotonic()
        self.h.hold("beckoning", 1.0)
        high_cmds, twists = self.h.commands_since(start)
        self.assertGreater(len(high_cmds), 0.5 / PERIOD)
        self.assertFalse(any(high_cmd_moves(m) for m in high_cmds))
        self.assertFalse(any(twist_moves(m) for m in twists))
        self.assertTrue(enable(True).success)
        self.assertTrue(self.h.wait(0.5, until=lambda: self.h.state_name() == "standing"), self.h.state_name())

    def test_estop_stops_at_once_and_needs_enable(self):
        self.walk()
        self.h.estop_pub.publish(True)
        t_estop = time.monotonic()
        stopped = self.h.hold("beckoning", 1.0, until=lambda: self.h.state_name() == "estop")
        self.assertTrue(stopped)

        def first_zero_since_estop():
            with self.h.lock:
                return next((t for t, m in self.h.high_cmds if t >= t_estop and not high_cmd_moves(m)), None)

        # The state topic can reach us before the high_cmd of the same cycle: wait for that command
        # (the latency is measured from its arrival, so a late stop still fails below).
        self.h.wait(0.5, until=lambda: first_zero_since_estop() is not None)
        first_zero = first_zero_since_estop()
        self.assertIsNotNone(first_zero, "no zero-velocity high_cmd within 0.5 s of the e-stop")
        rospy.loginfo("e-stop -> zero velocity on high_cmd: %.3f s", first_zero - t_estop)
        self.assertLess(first_zero - t_estop, PERIOD + 0.05)
        self.assertFalse(enable(True).success, "enable must be refused while the e-stop is active")
        self.h.estop_pub.publish(False)
        self.assertTrue(self.h.wait(0.5, until=lambda: self.h.state_name() == "disabled"), self.h.state_name())
        self.h.hold("beckoning", 1.5)
        self.assert_still(0.5, "e-stop released without enable")
        self.assertTrue(enable(True).success)
        self.h.hold("none", 0.5)
        moving = self.h.hold("beckoning", 5.0, until=lambda: self.h.speed()[0] > 0.2)
        self.assertTrue(moving, "enable did not restore motion")


class BadInputs(SimTestCase):
    """What an outside tester sent behavior_node: a beckoning without a bearing, a range of 1e9 m,
    probabilities of the wrong length or holding NaN. None may move the simulated Go1; every field the
    behaviour layer cannot believe is a fault (motion off until enabled again)."""
    user_xy = (10.0, 0.0)

    def setUp(self):
        super().setUp()
        self.assertTrue(enable(True).success)  # each case starts enabled, whatever the last one left
        self.h.hold("none", 0.5)

    def send(self, seconds, make, rate=30.0):
        """Publishes make() at `rate` for `seconds` (the tester's 30 Hz for 1.5 s)."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and not rospy.is_shutdown():
            self.h.gesture_pub.publish(make())
            time.sleep(1.0 / rate)

    def beckoning(self, **fields):
        distance, bearing = self.h.user_geometry()
        msg = gesture_message("beckoning", 0.95, "", distance, bearing, user_id=1)
        for name, value in fields.items():
            setattr(msg, name, value)
        return msg

    def assert_never_moves(self, make, what):
        start = time.monotonic()
        x0, y0, _ = self.h.pose()
        self.send(1.5, make)
        self.h.wait(0.3)
        high_cmds, twists = self.h.commands_since(start)
        self.assertFalse(any(high_cmd_moves(m) for m in high_cmds), what + ": high_cmd carried a velocity")
        self.assertFalse(any(twist_moves(m) for m in twists), what + ": cmd_vel carried a velocity")
        x, y, _ = self.h.pose()
        self.assertLess(math.hypot(x - x0, y - y0), 0.01, what + ": the robot moved")

    def test_a_beckoning_without_a_bearing_never_walks(self):
        self.assert_never_moves(lambda: self.beckoning(bearing=float("nan")), "bearing NaN")
        self.assertEqual(self.h.state_name(), "standing", "an unknown bearing is allowed, not a fault")
        self.assertIn("not both known", self.h.state.cause)

    def test_implausible_fields_fault_and_never_walk(self):
        cases = [("distance", dict(distance=1e9)), ("distance", dict(distance=float("inf"))),
                 ("bearing", dict(bearing=float("inf"))), ("bearing", dict(bearing=3.0)),
                 ("probabilities", dict(probabilities=[])),
                 ("probabilities", dict(probabilities=[0.95, 0.05, 0.0])),
                 ("probabilities", dict(probabilities=[0.1] * 10)),
                 ("probabilities", dict(probabilities=[0.95, float("nan"), 0.0, 0.0, 0.0, 0.05]))]
        for field, values in cases:
            self.assertTrue(enable(True).success)
            self.h.hold("none", 0.3)
            start = time.monotonic()
            self.assert_never_moves(lambda: self.beckoning(**values), "%s %s" % (field, values))
            self.assertEqual(self.h.state_name(), "fault", "%s %s" % (field, values))
            with self.h.lock:
                causes = [m.cause for t, m in self.h.states if t >= start and m.state == "fault"]
            self.assertTrue(any("'%s'" % field in c for c in causes), "%s: %s" % (field, causes[:1]))

    def test_a_walk_stops_when_the_bearing_is_lost(self):
        walking = self.h.hold("beckoning", 5.0, rate=30.0, until=lambda: self.h.speed()[0] > 0.3, user_id=0)
        self.assertTrue(walking, "never walked; state %s" % self.h.state_name())
        self.send(0.5, lambda: gesture_message("none", 0.95, "", self.h.user_geometry()[0], float("nan")))
        self.assertEqual(self.h.state_name(), "standing")
        self.assertTrue(self.h.wait(2.0, until=lambda: self.h.speed()[0] < 0.02), "still walking")

    def test_upper_case_gesture_names_are_read(self):
        walking = False
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and not walking:
            self.h.gesture_pub.publish(self.beckoning(gesture_name="BECKONING"))
            time.sleep(1.0 / 30.0)
            walking = self.h.speed()[0] > 0.3
        self.assertTrue(walking, "'BECKONING' did not act; state %s: %s" % (self.h.state_name(), self.h.state.cause))


class DisabledStart(SimTestCase):
    def test_starts_disabled_until_enabled(self):
        self.assertEqual(self.h.state_name(), "disabled")
        self.h.hold("beckoning", 2.0)
        self.assertEqual(self.h.state_name(), "disabled")
        self.assert_still(0.5, "motion before enable")
        self.assertTrue(enable(True).success)
        moving = self.h.hold("beckoning", 5.0, until=lambda: self.h.speed()[0] > 0.2)
        self.assertTrue(moving, "no motion after enable")


SCENARIOS = {
    "safety": Safety, "disabled_start": DisabledStart, "bad_inputs": BadInputs,
    "beckoning": Beckoning, "pointing": Pointing, "thumbs_down": ThumbsDown, "tilt_and_stop": TiltAndStop,
    "flicker": Flicker, "watchdog": Watchdog, "restart": Restart, "low_camera": LowCamera,
}

if __name__ == "__main__":
    scenario = next((a for a in sys.argv[1:] if a in SCENARIOS), None)
    if scenario is None:
        sys.exit("usage: behavior_sim_test.py {%s}" % "|".join(SCENARIOS))
    rospy.init_node("behavior_sim_test_" + scenario)
    rostest.rosrun("urgr", "behavior_" + scenario, SCENARIOS[scenario], sys.argv)
