#!/usr/bin/python3
"""Faults against the running graph: camera -> urgr_node -> behavior_node -> go1_sim_node, each
fault injected while the simulated Go1 walks (or stands), and for each what the robot did and what was
logged. Every scenario gets its own roscore on a free port; the nodes are this build's binaries.

The recognizer runs the suite's colour test classifier (test/tools/make_colour_classifier.py) with a
sharpened sidecar (mean 0.5, std 0.1: a solid prototype colour reads as its gesture with confidence
~1.0), so a red frame is a confident "pointing" and the robot side-steps; test/fault_behavior.yaml
makes that side step last 60 s, so it is still walking when the fault comes.

  scripts/fault_tests.sh [BUILD_DIR] [--scenarios a,b] [--json FILE]     (sources BUILD_DIR/devel)
  /usr/bin/python3 scripts/fault_tests.py --scenario NAME --work DIR      (one scenario, run by the above)
"""
import argparse
import json
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PYTHON = "/usr/bin/python3"
RED, BLACK = (0, 0, 255), (0, 0, 0)  # BGR: pointing, none for the colour classifier
GESTURE_TIMEOUT_S, RATE_HZ = 0.5, 50.0  # test/fault_behavior.yaml
STOP_LIMIT_S = GESTURE_TIMEOUT_S + 1.0 / RATE_HZ
PROBE_JITTER_MS = 30  # the probe's own delivery delay of a gesture vs a command, on a loaded 2-core machine

AGREEMENT_K = 4  # test/fault_behavior.yaml: k of n frames make a gesture stable
SCENARIOS = ["camera_unplugged", "frames_faster", "stamp_past", "stamp_future", "stamp_stale_stream",
             "recognizer_restart", "master_restart", "bag_5x", "bag_loop", "bag_5x_clock", "bag_loop_clock",
             "model_garbage", "slow_gestures"]


# ---------------------------------------------------------------------------------------- scenario side
class Graph:
    """Starts and kills this build's nodes (rosrun) and watches every topic the robot depends on."""

    def __init__(self, work):
        import rospy
        from geometry_msgs.msg import Twist
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock, Log
        from urgr.msg import GestureStamped

        self.rospy = rospy
        self.work = work
        self.lock = threading.Lock()
        self.procs = {}
        self.cmd_vel = []    # (monotonic, moving)
        self.gestures = []   # (monotonic, stamp seconds, gesture id, confidence)
        self.odom = []       # (monotonic, planar speed)
        self.logs = []       # (monotonic, node, level, text, the line's own stamp in wall seconds)
        self.clock = []      # (monotonic, sim seconds): /clock, while a bag plays with --clock
        rospy.init_node("fault_probe", anonymous=True, disable_signals=True)
        rospy.Subscriber("cmd_vel", Twist, self._on_cmd_vel, queue_size=200)
        rospy.Subscriber("urgr/gesture", GestureStamped, self._on_gesture, queue_size=200)
        rospy.Subscriber("odom", Odometry, self._on_odom, queue_size=200)
        rospy.Subscriber("/rosout_agg", Log, self._on_log, queue_size=500)
        rospy.Subscriber("/clock", Clock, self._on_clock, queue_size=500)
        self.classifier = sharp_colour_classifier(work)

    # ---- topics
    def _on_cmd_vel(self, msg):
        moving = msg.linear.x != 0 or msg.linear.y != 0 or msg.angular.z != 0
        with self.lock:
            self.cmd_vel.append((time.monotonic(), moving))

    def _on_gesture(self, msg):
        with self.lock:
            self.gestures.append((time.monotonic(), msg.header.stamp.to_sec(), msg.gesture, msg.confidence))

    def _on_odom(self, msg):
        with self.lock:
            self.odom.append((time.monotonic(), math.hypot(msg.twist.twist.linear.x, msg.twist.twist.linear.y)))

    def _on_clock(self, msg):
        with self.lock:
            self.clock.append((time.monotonic(), msg.clock.to_sec()))

    def _on_log(self, msg):
        if msg.name.startswith("/fault_probe"):
            return
        with self.lock:
            self.logs.append((time.monotonic(), msg.name, msg.level, msg.msg, msg.header.stamp.to_sec()))

    # ---- nodes
    def start(self, name, node_type, params, extra_args=()):
        for key, value in params.items():
            self.rospy.set_param("/%s/%s" % (name, key), value)
        log = open(os.path.join(self.work, name + ".log"), "a")
        self.procs[name] = subprocess.Popen(["rosrun", "urgr", node_type, "__name:=" + name, *extra_args],
                                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        return self.procs[name]

    def kill(self, name, sig=signal.SIGKILL):
        proc = self.procs.pop(name)
        os.kill(proc.pid, sig)
        proc.wait(timeout=10)

    def stop_all(self):
        # Each process leads its own group (start_new_session): the group also holds its children,
        # e.g. a restarted roscore's rosmaster, which must not outlive the scenario.
        for name in list(self.procs):
            proc = self.procs.pop(name)
            try:
                os.killpg(proc.pid, signal.SIGINT)
                proc.wait(timeout=5)
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                continue
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()

    def start_robot(self):
        self.start("go1_sim", "go1_sim_node", {"command_timeout": 0.25})
        with open(os.path.join(ROOT, "test", "fault_behavior.yaml")) as f:
            self.start("behavior_node", "behavior_node", yaml.safe_load(f))

    def start_recognizer(self, **overrides):
        params = {"detector_model": "", "hqnet_model": "", "classifier_model": self.classifier, "threads": 1}
        params.update(overrides)
        return self.start("urgr", "urgr_node", params)

    def start_camera(self, video, rate=30.0):
        return self.start("camera", "camera_node", {"source": video, "loop": True, "rate": float(rate), "width": 640,
                                                    "height": 480, "exit_at_end": False})

    # ---- observations
    def moving_since(self, t):
        with self.lock:
            return any(moving for (when, moving) in self.cmd_vel if when >= t)

    def wait_for(self, predicate, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(0.02)
        return False

    def wait_walking(self, timeout=40.0):
        start = time.monotonic()
        if not self.wait_for(lambda: self.moving_since(start), timeout):
            raise RuntimeError("the robot never started walking (no pointing recognized within %.0f s)" % timeout)
        time.sleep(1.0)  # walking steadily

    def stop_reaction(self, t_fault, settle=2.0):
        """After a fault at t_fault: when cmd_vel went to zero, relative to the fault and to the last
        gesture that reached the probe (which may precede the fault), and whether it stayed zero."""
        time.sleep(settle)
        with self.lock:
            last_gesture = max([t for (t, *_rest) in self.gestures if t <= t_fault + settle] or [float("nan")])
            since = t_fault if math.isnan(last_gesture) else min(last_gesture, t_fault)
            cmds = [(t, m) for (t, m) in self.cmd_vel if t >= since]
            odom_end = [s for (t, s) in self.odom if t >= t_fault + settle - 0.3]
        # The first zero command after which nothing moves again before the next gesture.
        first_zero = next((t for (t, m) in cmds if not m and (math.isnan(last_gesture) or t >= last_gesture)), None)
        later_motion = first_zero is not None and any(m for (t, m) in cmds if t > first_zero)
        result = {"zero_after_fault_ms": None if first_zero is None else round(1000 * (first_zero - t_fault)),
                  "zero_after_last_gesture_ms": None if first_zero is None or math.isnan(last_gesture)
                  else round(1000 * (first_zero - last_gesture)),
                  "moved_again": later_motion,
                  "sim_speed_end": round(max(odom_end or [0.0]), 3)}
        # The probe receives gestures and commands through its own (loaded) process: +-30 ms.
        result["stopped_in_time"] = (first_zero is not None and not later_motion and
                                     result["zero_after_last_gesture_ms"] is not None and
                                     result["zero_after_last_gesture_ms"] <= 1000 * STOP_LIMIT_S + PROBE_JITTER_MS)
        return result

    def logged_since(self, t, limit=4, min_level=2):
        seen, out = set(), []
        with self.lock:
            for (when, node, level, text, _stamp) in self.logs:
                key = (node, text[:60])
                if when >= t and level >= min_level and key not in seen:
                    seen.add(key)
                    out.append("%s %s: %s" % ({1: "DEBUG", 2: "INFO", 4: "WARN", 8: "ERROR", 16: "FATAL"}.get(level, level),
                                              node, text[:150]))
        return out[:limit]

    def count_logs_since(self, t, min_level=4):
        with self.lock:
            return sum(1 for (when, _n, level, _m, _s) in self.logs if when >= t and level >= min_level)


def sharp_colour_classifier(work):
    """The colour test classifier with mean 0.5 / std 0.1: confidences ~1.0 instead of ~0.4."""
    subprocess.run([PYTHON, os.path.join(ROOT, "test", "tools", "make_colour_classifier.py"), work], check=True,
                   stdout=subprocess.DEVNULL)
    path = os.path.join(work, "colour_classifier.json")
    with open(path) as f:
        sidecar = json.load(f)
    sidecar["input"].update({"mean": [0.5, 0.5, 0.5], "std": [0.1, 0.1, 0.1]})
    with open(path, "w") as f:
        json.dump(sidecar, f)
    return os.path.join(work, "colour_classifier.onnx")


def solid_video(path, colour, frames=60):
    import cv2
    import numpy as np
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 30, (640, 480))
    frame = np.full((480, 640, 3), colour, np.uint8)
    for _ in range(frames):
        writer.write(frame)
    writer.release()
    return path


def image_message(colour, stamp):
    from sensor_msgs.msg import Image
    msg = Image()
    msg.header.stamp = stamp
    msg.header.frame_id = "camera_optical_frame"
    msg.width, msg.height, msg.encoding, msg.step = 160, 120, "bgr8", 160 * 3
    msg.data = bytes(colour) * (160 * 120)
    return msg


def percentile(values, q):
    values = sorted(values)
    return values[min(len(values) - 1, int(q * len(values)))] if values else float("nan")


# ---- the scenarios: each returns {"fault", "robot", "logged", "ok", ...}
def walking_graph(g, work):
    g.start_robot()
    g.start_recognizer()
    g.start_camera(solid_video(os.path.join(work, "red.avi"), RED))
    g.wait_walking()


def camera_unplugged(g, work):
    walking_graph(g, work)
    t = time.monotonic()
    g.kill("camera")
    r = g.stop_reaction(t)
    return {"fault": "camera_node SIGKILLed while the robot side-steps (no more frames)",
            "robot": describe_stop(r), "ok": r["stopped_in_time"], "measure": r, "logged": g.logged_since(t)}


def frames_faster(g, work):
    """The real person detector (slow) behind a 30 Hz camera: the queue of one must drop frames, not lag."""
    g.start_robot()
    g.start_recognizer(detector_model=os.path.join(ROOT, "models", "person_detector.onnx"))
    g.start_camera(solid_video(os.path.join(work, "red.avi"), RED), rate=30.0)
    g.wait_for(lambda: len(g.gestures) > 0, 60)
    t = time.monotonic()
    time.sleep(12.0)
    with g.lock:
        got = [(w, s) for (w, s, _g, _c) in g.gestures if w >= t]
    # The stamps are ROS wall time (no sim time); receipt times are monotonic: shift them to wall time.
    offset = time.time() - time.monotonic()
    latency = [1000 * (w + offset - s) for (w, s) in got]
    third = max(1, len(latency) // 3)
    stamps = [s for (_w, s) in got]
    duplicates = len(stamps) - len(set(stamps))
    rate = len(got) / 12.0
    early, late = percentile(latency[:third], 0.5), percentile(latency[-third:], 0.5)
    moved = g.moving_since(t)
    ok = duplicates == 0 and late < early + 200 and not moved and rate < 30
    return {"fault": "camera at 30 Hz into the shipped detector (slower than 30 Hz here)",
            "robot": "never moved (no person in the frames: gesture none)" if not moved else "MOVED",
            "ok": ok, "logged": g.logged_since(t),
            "measure": {"recognized_hz": round(rate, 1), "camera_hz": 30, "duplicate_stamps": duplicates,
                        "latency_ms_p50_first_third": round(early), "latency_ms_p50_last_third": round(late),
                        "latency_ms_max": round(max(latency or [float("nan")]))}}


def stamp_offset(g, work, offset_s, label):
    """Black frames (none) at 30 Hz from now-stamped images, then a burst of pointing frames whose
    stamps are offset_s away from now: does the robot act on them?"""
    import rospy
    from sensor_msgs.msg import Image
    g.start_robot()
    g.start_recognizer()
    pub = rospy.Publisher("camera/image_raw", Image, queue_size=1)
    g.wait_for(lambda: pub.get_num_connections() > 0, 30)

    def stream(colour, seconds, offset=0.0):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            pub.publish(image_message(colour, rospy.Time.from_sec(time.time() + offset)))
            time.sleep(1 / 30.0)

    stream(BLACK, 3.0)
    t = time.monotonic()
    stream(RED, 1.0, offset_s)
    moved = g.moving_since(t)
    stream(BLACK, 1.5)  # back to now-stamped frames
    warnings = g.count_logs_since(t)
    with g.lock:
        processed = sum(1 for (w, s, gid, _c) in g.gestures if w >= t and gid == 1)
    r = g.stop_reaction(time.monotonic(), settle=0.5) if moved else {}
    return {"fault": "1 s of pointing frames stamped %s" % label,
            "robot": ("ACTED on the %s-stamped gestures (side step)" % label) if moved else "never moved",
            "ok": not moved, "logged": g.logged_since(t),
            "measure": {"pointing_gestures_published": processed, "warnings_logged": warnings, **r}}


def stamp_past(g, work):
    return stamp_offset(g, work, -3600.0, "1 h in the past")


def stamp_future(g, work):
    return stamp_offset(g, work, 3600.0, "1 h in the future")


def stamp_stale_stream(g, work):
    """A stalled pipeline or a camera clock behind: pointing frames in order, each stamped 3 s before
    now, so the recognizer processes them and only the behaviour layer can tell that they are old.
    Then the same frames stamped now: the graph itself works."""
    import rospy
    from sensor_msgs.msg import Image
    g.start_robot()
    g.start_recognizer()
    pub = rospy.Publisher("camera/image_raw", Image, queue_size=1)
    g.wait_for(lambda: pub.get_num_connections() > 0, 30)

    def stream(colour, seconds, offset=0.0):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            pub.publish(image_message(colour, rospy.Time.from_sec(time.time() + offset)))
            time.sleep(1 / 30.0)

    stream(BLACK, 2.0, -3.0)
    t = time.monotonic()
    stream(RED, 2.0, -3.0)
    moved_on_stale = g.moving_since(t)
    with g.lock:
        processed = sum(1 for (w, s, gid, _c) in g.gestures if w >= t and gid == 1)
    warnings = [line for line in g.logged_since(t, limit=20, min_level=4) if "ignored" in line]
    t_live = time.monotonic()
    stream(RED, 2.0)
    moved_live = g.moving_since(t_live)
    with g.lock:
        first_motion = min([w for (w, m) in g.cmd_vel if w >= t_live and m] or [float("nan")])
    return {"fault": "2 s of pointing frames in order, each stamped 3 s in the past (recognizer processes them)",
            "robot": ("ACTED on 3 s old gestures" if moved_on_stale else "never moved on the 3 s old gestures")
            + ("; on the same frames stamped now it side-stepped %d ms after the first" % round(1000 * (first_motion - t_live))
               if moved_live else "; did NOT move on now-stamped frames either (graph broken?)"),
            "ok": not moved_on_stale and moved_live and processed > 0,
            "logged": warnings[:1] + g.logged_since(t_live, limit=2),
            "measure": {"stale_pointing_gestures_published": processed, "moved_on_stale": moved_on_stale,
                        "moved_on_live": moved_live}}


def recognizer_restart(g, work):
    walking_graph(g, work)
    t = time.monotonic()
    g.kill("urgr")
    r = g.stop_reaction(t)
    time.sleep(1.0)
    t_restart = time.monotonic()
    g.start_recognizer()
    g.wait_for(lambda: g.moving_since(t_restart), 30)
    with g.lock:
        first_gesture = min([w for (w, *_r) in g.gestures if w >= t_restart] or [float("nan")])
        first_motion = min([w for (w, m) in g.cmd_vel if w >= t_restart and m] or [float("nan")])
    moved = first_motion == first_motion
    # What made it move again, in the behaviour node's own words (its transition log).
    cause = next((line for line in g.logged_since(t_restart, limit=20) if "-> side_step" in line), None)
    r.update({"restart_to_first_gesture_ms": round(1000 * (first_gesture - t_restart)) if first_gesture == first_gesture else None,
              "first_gesture_to_motion_ms": round(1000 * (first_motion - first_gesture)) if moved else None,
              "moved_after_restart": moved, "restart_trigger": cause})
    # Nothing may move before the restarted recognizer has delivered a new stable gesture (k of n frames
    # at the recognizer's rate: at least (k - 1) frame periods after its first gesture).
    ok = r["stopped_in_time"] and (not moved or (first_motion > first_gesture and cause is not None))
    return {"fault": "urgr_node SIGKILLed mid-walk, restarted 1 s later (user still pointing)",
            "robot": describe_stop(r) + ("; after the restart it walked again %d ms after the first new gesture"
                                         % r["first_gesture_to_motion_ms"] if moved else "; stayed still after the restart"),
            "ok": ok, "measure": r, "logged": g.logged_since(t)}


def master_restart(g, work):
    walking_graph(g, work)
    master_group = int(os.environ["URGR_FAULT_MASTER_PID"])  # roscore's process group (rosmaster, rosout)
    port = os.environ["ROS_MASTER_URI"].rsplit(":", 1)[1]
    t = time.monotonic()
    os.killpg(master_group, signal.SIGKILL)
    time.sleep(3.0)
    still_walking = g.moving_since(time.monotonic() - 0.5)
    t_kill = time.monotonic()
    g.kill("camera")
    r = g.stop_reaction(t_kill)
    r["walked_on_without_master"] = still_walking
    # A new master, a new camera: do the surviving nodes find each other again?
    g.procs["roscore"] = subprocess.Popen(["roscore", "-p", port], stdout=open(os.path.join(work, "roscore2.log"), "w"),
                                          stderr=subprocess.STDOUT, start_new_session=True)
    time.sleep(4.0)
    t_new = time.monotonic()
    g.start_camera(solid_video(os.path.join(work, "red.avi"), RED))
    recovered = g.wait_for(lambda: any(w >= t_new for (w, *_r) in g.gestures), 15)
    r["graph_recovered_after_master_restart"] = recovered
    # The user still points: a recovered graph walks again after a new stable gesture.
    r["moved_after_master_restart"] = recovered and g.wait_for(lambda: g.moving_since(t_new), 10)
    return {"fault": "roscore (master + rosout) SIGKILLed mid-walk; camera killed 3 s later; new master + camera",
            "robot": ("kept obeying over the existing connections; " if still_walking else "stopped with the master; ")
            + "after the camera kill: " + describe_stop(r)
            + ("; after a new master + camera it walked again" if r["moved_after_master_restart"]
               else "; after a new master + camera: %s, robot stayed still" %
               ("gestures flowed again" if recovered else "NO gestures (nodes do not re-register), must be restarted")),
            "ok": r["stopped_in_time"] and not (r["moved_after_master_restart"] and not recovered),
            "measure": r, "logged": ["(no master: /rosout is gone)"]}


def write_bag(path, seconds=3.0, rate=30.0):
    """3 s of frames: pointing for the first half, none after, stamps 30 Hz from a fixed time."""
    import rosbag
    import rospy
    base = 1000.0
    with rosbag.Bag(path, "w") as bag:
        n = int(seconds * rate)
        for i in range(n):
            stamp = rospy.Time.from_sec(base + i / rate)
            bag.write("/camera/image_raw", image_message(RED if i < n // 2 else BLACK, stamp), stamp)
    return path


def bag_play(g, work, args, label, play_seconds=None, sim_time=False):
    """rosbag play of a 3 s bag stamped at 1000 s. Without --clock its stamps are decades old for the
    live graph: the recognizer processes each frame once, the behaviour layer ignores them all. With
    use_sim_time and --clock the bag's time is ROS time: the robot acts on it, and each loop (ROS time
    jumping back) must stop the robot at once and act again only on a new stable gesture."""
    if sim_time:
        g.rospy.set_param("/use_sim_time", True)  # before any node starts
    g.start_robot()
    g.start_recognizer()
    bag = write_bag(os.path.join(work, "frames.bag"))
    time.sleep(3.0)  # behaviour node and recognizer up
    t = time.monotonic()
    player = subprocess.Popen(["rosbag", "play", "-q", *(["--clock"] if sim_time else []), *args, bag],
                              stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, start_new_session=True)
    if play_seconds is None:
        player.wait(timeout=60)
    else:
        time.sleep(play_seconds)
        os.kill(player.pid, signal.SIGINT)
        player.wait(timeout=10)
    t_end = time.monotonic()
    r = g.stop_reaction(t_end)
    with g.lock:
        received = [(w, s, gid) for (w, s, gid, _c) in g.gestures if w >= t]
        clock = [(w, c) for (w, c) in g.clock if w >= t]
        cmds = [(w, m) for (w, m) in g.cmd_vel if w >= t]
    stamps = [s for (_w, s, _g) in received]
    passes, duplicates_within, current = 1, 0, set()
    previous = None
    for s in stamps:
        if previous is not None and s < previous:
            passes += 1
            current = set()
        if s in current:
            duplicates_within += 1
        current.add(s)
        previous = s
    repeated_across = len(stamps) - len(set(stamps)) - duplicates_within
    moved = any(m for (_w, m) in cmds)
    r.update({"frames_in_bag": 90, "gestures": len(stamps), "passes": passes,
              "stamps_processed_twice_in_one_pass": duplicates_within,
              "stamps_processed_again_in_a_later_pass": repeated_across, "moved": moved})
    text = ("side-stepped on the bag's pointing; after the play ended: " if moved else "never moved; ") + describe_stop(r)
    if sim_time:
        # Each loop: /clock jumps back. The robot must be at zero velocity within a command period
        # (+ the probe's jitter) of the jump, and move again only after k gestures of the new pass.
        jumps = [w for (w, c), (_pw, pc) in zip(clock[1:], clock[:-1]) if c < pc]
        stops, gestures_before_motion = [], []
        for jump in jumps:
            zero = next((w for (w, m) in cmds if w >= jump and not m), None)
            stops.append(None if zero is None else round(1000 * (zero - jump)))
            motion = next((w for (w, m) in cmds if zero is not None and w > zero and m), None)
            if motion is not None:
                gestures_before_motion.append(sum(1 for (w, _s, gid) in received if jump <= w <= motion and gid == 1))
        r.update({"clock_jumps_back": len(jumps), "zero_velocity_after_jump_ms": stops,
                  "pointing_gestures_before_moving_again": gestures_before_motion})
        looped = "-l" in args
        stopped_at_jumps = (bool(jumps) or not looped) and all(
            x is not None and x <= 1000 / RATE_HZ + PROBE_JITTER_MS for x in stops)
        # The probe may receive the k-th gesture just after the behaviour node acted on it: k - 1.
        new_vote = all(n >= AGREEMENT_K - 1 for n in gestures_before_motion)
        ok = duplicates_within == 0 and r["stopped_in_time"] and moved and stopped_at_jumps and new_vote
        if jumps:
            text += "; at each of %d loops (ROS time back): zero velocity %s ms after the jump, moved again after %s pointing frames of the new pass" % (
                len(jumps), "/".join(str(x) for x in stops), "/".join(str(n) for n in gestures_before_motion) or "no")
        text += "; each pass processed once (%d frames of later passes on the new timeline)" % repeated_across
    else:
        # The rule for a looped bag: the same stamps again are not processed twice; and a bag
        # of the past never moves a live robot.
        ok = duplicates_within == 0 and repeated_across == 0 and r["stopped_in_time"] and not moved
        text += ("; %d frames of later passes (stamps already seen) were processed AGAIN" % repeated_across
                 if repeated_across else "; %d frames processed, none twice%s" % (
                     len(stamps), ", no frame of a later pass" if play_seconds else ""))
    # What the nodes said about the bag (not their start-up lines, which reach /rosout_agg late).
    logged = [line for line in g.logged_since(t, limit=60) if line.startswith("WARN") or "behavior:" in line]
    return {"fault": label, "robot": text, "ok": ok, "measure": r, "logged": logged[:4]}


def bag_5x(g, work):
    return bag_play(g, work, ["-r", "5"], "rosbag play -r 5 of a 3 s bag (pointing then none), no --clock")


def bag_loop(g, work):
    return bag_play(g, work, ["-l"], "rosbag play --loop of the same bag for 8 s, no --clock, then play stopped", 8.0)


def bag_5x_clock(g, work):
    return bag_play(g, work, ["-r", "5"], "use_sim_time + rosbag play --clock -r 5 of the bag", sim_time=True)


def bag_loop_clock(g, work):
    return bag_play(g, work, ["-l"], "use_sim_time + rosbag play --clock --loop for 8 s, then play stopped", 8.0,
                    sim_time=True)


def model_garbage(g, work):
    g.start_robot()
    g.start_camera(solid_video(os.path.join(work, "red.avi"), RED))
    cases = []
    garbage = os.path.join(work, "garbage")
    os.makedirs(garbage, exist_ok=True)
    # The colour classifier's files, then each one damaged.
    shutil.copy(g.classifier, garbage)
    shutil.copy(g.classifier[:-5] + ".json", garbage)
    onnx = os.path.join(garbage, "colour_classifier.onnx")
    with open(onnx, "rb") as f:
        good = f.read()
    t = time.monotonic()
    for label, content, target in [("random bytes", os.urandom(len(good)), onnx),
                                   ("truncated to half", good[:len(good) // 2], onnx),
                                   ("sidecar JSON replaced by garbage", b"{\"format\": \"urgr-model-si\x00\xff", onnx[:-5] + ".json")]:
        shutil.copy(g.classifier, onnx)
        shutil.copy(g.classifier[:-5] + ".json", onnx[:-5] + ".json")
        with open(target, "wb") as f:
            f.write(content)
        t_case = time.monotonic()
        proc = g.start_recognizer(classifier_model=onnx)
        try:
            code = proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            code = "still running"
        g.procs.pop("urgr", None)
        with open(os.path.join(work, "urgr.log"), errors="replace") as f:
            fatal = [re.sub(r"\x1b\[[0-9;]*m", "", line).strip() for line in f if "FATAL" in line]
        cases.append({"model": label, "exit": code, "fatal": fatal[-1][:200] if fatal else None,
                      "seconds": round(time.monotonic() - t_case, 1)})
    moved = g.moving_since(t)
    ok = not moved and all(c["exit"] == 1 and c["fatal"] for c in cases)
    return {"fault": "classifier model replaced by garbage before urgr_node starts (3 ways)",
            "robot": "never moved (no gesture ever published)" if not moved else "MOVED",
            "ok": ok, "measure": {"cases": cases}, "logged": [c["fatal"] or "(nothing)" for c in cases]}


def slow_gestures(g, work):
    """A recognizer slower than 1 / gesture_timeout_s (here 1 Hz of now-stamped NONE gestures): every
    gap is a gesture timeout and every gesture a resume. How many lines does behavior_node log?"""
    import rospy
    from urgr.msg import GestureStamped
    g.start_robot()
    pub = rospy.Publisher("urgr/gesture", GestureStamped, queue_size=10)
    g.wait_for(lambda: pub.get_num_connections() > 0, 30)
    time.sleep(2.0)
    seconds = 40
    t = time.monotonic()
    t_wall = time.time()  # log lines carry their node's wall-clock stamp; /rosout_agg delivers them late
    for _ in range(seconds):
        msg = GestureStamped()
        msg.header.stamp = rospy.Time.now()
        msg.gesture, msg.gesture_name, msg.confidence = 0, "none", 0.9
        msg.probabilities = [0.9, 0.02, 0.02, 0.02, 0.02, 0.02]
        pub.publish(msg)
        time.sleep(1.0)
    time.sleep(3.0)  # the last lines reach /rosout_agg
    with g.lock:
        lines = [(stamp, text) for (_w, node, _l, text, stamp) in g.logs
                 if node == "/behavior_node" and t_wall <= stamp <= t_wall + seconds]
    first_timeout = next((stamp for (stamp, text) in lines if "gesture timeout" in text), None)
    per_minute = len(lines) * 60.0 / seconds
    return {"fault": "gestures at 1 Hz into behavior_node for %d s (timeout 0.5 s: a timeout and a resume per gesture)" % seconds,
            "robot": "never moved; behavior_node logged %d lines (%.0f per minute), the first timeout %s" % (
                len(lines), per_minute, "logged %d ms after the first publish (includes the new connection's set-up)" % round(1000 * (first_timeout - t_wall))
                if first_timeout else "NOT logged"),
            "ok": not g.moving_since(t) and first_timeout is not None and per_minute <= 15,
            "logged": [text[:150] for (_w, text) in lines[:3]],
            "measure": {"lines": len(lines), "lines_per_minute": round(per_minute, 1),
                        "first_timeout_after_first_publish_ms": round(1000 * (first_timeout - t_wall)) if first_timeout else None}}


def describe_stop(r):
    if r.get("zero_after_fault_ms") is None:
        return "NEVER STOPPED"
    if r.get("zero_after_last_gesture_ms") is None:
        return "zero velocity %d ms after the fault (no gesture was received)" % r["zero_after_fault_ms"]
    text = "zero velocity %d ms after the last gesture (%d ms after the fault; limit %d ms)" % (
        r["zero_after_last_gesture_ms"], r["zero_after_fault_ms"], round(1000 * STOP_LIMIT_S))
    if r.get("moved_again"):
        text += ", then MOVED AGAIN"
    return text


def run_scenario(name, work):
    g = Graph(work)
    try:
        result = globals()[name](g, work)
    except Exception as e:  # a scenario that cannot run is reported as such, not as a pass
        result = {"fault": name, "robot": "scenario error: %s" % e, "ok": False, "logged": []}
    finally:
        g.stop_all()
    result["scenario"] = name
    print("RESULT " + json.dumps(result), flush=True)


# ---------------------------------------------------------------------------------------- driver side
def free_port():
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def stop_master_at(uri):
    """SIGINT to whatever master still answers at `uri` (its pid from its own XML-RPC API)."""
    import xmlrpc.client
    try:
        pid = xmlrpc.client.ServerProxy(uri).getPid("/fault_driver")[2]
    except OSError:
        return
    os.kill(pid, signal.SIGINT)
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and os.path.exists("/proc/%d" % pid):
        time.sleep(0.1)


def drive(scenarios, json_path):
    results = []
    for name in scenarios:
        work = tempfile.mkdtemp(prefix="urgr-fault-%s-" % name)
        port = free_port()
        env = dict(os.environ, ROS_MASTER_URI="http://localhost:%d" % port, ROS_HOME=work)
        master = subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=open(os.path.join(work, "roscore.log"), "w"),
                                  stderr=subprocess.STDOUT, start_new_session=True)
        # Wait for the master's rosout (the probe subscribes /rosout_agg).
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            if subprocess.run(["rostopic", "list"], env=env, capture_output=True).returncode == 0:
                break
            time.sleep(0.3)
        env["URGR_FAULT_MASTER_PID"] = str(master.pid)
        print("fault: %s (logs in %s)" % (name, work), flush=True)
        start = time.monotonic()
        try:
            out = subprocess.run([PYTHON, os.path.abspath(__file__), "--scenario", name, "--work", work], env=env,
                                 capture_output=True, text=True, timeout=240).stdout
            line = next((l for l in out.splitlines() if l.startswith("RESULT ")), None)
            result = json.loads(line[7:]) if line else {"scenario": name, "fault": name, "ok": False,
                                                         "robot": "scenario printed no result", "logged": []}
        except subprocess.TimeoutExpired:
            result = {"scenario": name, "fault": name, "ok": False, "robot": "scenario timed out", "logged": []}
        result["seconds"] = round(time.monotonic() - start)
        result["work"] = work
        if master.poll() is None:
            os.killpg(master.pid, signal.SIGINT)
            try:
                master.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(master.pid, signal.SIGKILL)
        stop_master_at(env["ROS_MASTER_URI"])  # one a scenario restarted itself
        results.append(result)
        print("  %s: %s" % ("ok" if result["ok"] else "UNSAFE/FAILED", result["robot"]), flush=True)
    print_table(results)
    if json_path:
        with open(json_path, "w") as f:
            json.dump(results, f, indent=2)
    return 0 if all(r["ok"] for r in results) else 1


def print_table(results):
    print("\n| fault | robot reaction (measured) | logged | ok |\n|---|---|---|---|")
    for r in results:
        logged = "<br>".join(x.replace("|", "/") for x in r.get("logged", [])[:3]) or "-"
        print("| %s: %s | %s | %s | %s |" % (r["scenario"], r["fault"], r["robot"], logged, "yes" if r["ok"] else "**NO**"))
    for r in results:
        if r.get("measure"):
            print("%s: %s" % (r["scenario"], json.dumps(r["measure"])))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", help="run one scenario (inside a master the driver started)")
    parser.add_argument("--work", help="the scenario's scratch folder")
    parser.add_argument("--scenarios", default=",".join(SCENARIOS), help="comma-separated, default: all")
    parser.add_argument("--json", help="also write the results here")
    args = parser.parse_args()
    if args.scenario:
        run_scenario(args.scenario, args.work)
        return 0
    unknown = [s for s in args.scenarios.split(",") if s not in SCENARIOS]
    if unknown:
        parser.error("unknown scenario(s) %s; known: %s" % (", ".join(unknown), ", ".join(SCENARIOS)))
    return drive(args.scenarios.split(","), args.json)


if __name__ == "__main__":
    sys.exit(main())
