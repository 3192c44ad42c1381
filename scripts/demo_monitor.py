#!/usr/bin/python3
"""Prints what the demo graph does, one line per change, and a summary when the demo ends.

Subscribes urgr/gesture (and, when the behaviour layer runs, high_cmd and behavior/state). With
~labels (a labels.jsonl whose lines carry "frame" and "gesture"), it also scores the recognitions
against the clip's ground truth. A gesture is matched to its frame by stamp through camera_info
(published with every frame, same stamp): roscpp rewrites header.seq with each publisher's own count,
so the seq of camera_info is the frame's index in the clip, while the seq of urgr/gesture counts
urgr_node's messages (fewer, when frames are dropped).
"""
import json
import math
import statistics
import threading

import rospy

from sensor_msgs.msg import CameraInfo

from urgr.msg import BehaviorState, GestureStamped, HighCmd

MODES = {0: "idle", 1: "force stand", 2: "walk", 5: "stand down", 6: "stand up", 7: "damping", 8: "recovery"}


class DemoMonitor:
    def __init__(self):
        self.lock = threading.Lock()
        self.start = None
        self.gestures = []      # (arrival - stamp) latency, message
        self.last_gesture = None
        self.last_command = None
        self.commands = 0
        self.motion_commands = 0
        self.states = []
        self.labels = self.load_labels(rospy.get_param("~labels", ""))
        self.frame_of_stamp = {}  # camera stamp (ns) -> frame index in the clip
        if self.labels is not None:
            rospy.Subscriber("camera/camera_info", CameraInfo, self.on_camera_info, queue_size=100)
        rospy.Subscriber("urgr/gesture", GestureStamped, self.on_gesture, queue_size=50)
        rospy.Subscriber("high_cmd", HighCmd, self.on_command, queue_size=50)
        rospy.Subscriber("behavior/state", BehaviorState, self.on_state, queue_size=50)

    @staticmethod
    def load_labels(path):
        if not path:
            return None
        labels = {}
        with open(path) as f:
            for line in f:
                if line.strip():
                    record = json.loads(line)
                    labels[int(record["frame"])] = record["gesture"]
        rospy.loginfo("demo: scoring against %d labelled frames from %s", len(labels), path)
        return labels

    def on_camera_info(self, msg):
        with self.lock:
            self.frame_of_stamp[msg.header.stamp.to_nsec()] = msg.header.seq

    def elapsed(self):
        now = rospy.get_time()
        if self.start is None:
            self.start = now
        return now - self.start

    def on_gesture(self, msg):
        latency = (rospy.Time.now() - msg.header.stamp).to_sec()
        with self.lock:
            self.gestures.append((latency, msg))
            key = (msg.gesture_name, msg.user_found)
            if key != self.last_gesture:
                self.last_gesture = key
                where = "no user" if not msg.user_found else (
                    "user %.1f m" % msg.distance if not math.isnan(msg.distance) else "user at ? m")
                print("[%7.2f s] gesture %-11s %3.0f%%  %s, %d person(s)%s" % (
                    self.elapsed(), msg.gesture_name, 100 * msg.confidence, where, msg.persons,
                    ", HQ-Net" if msg.enhanced else ""), flush=True)

    def on_command(self, msg):
        with self.lock:
            self.commands += 1
            moving = msg.mode == 2 and (abs(msg.velocity[0]) > 1e-3 or abs(msg.velocity[1]) > 1e-3 or abs(msg.yawSpeed) > 1e-3)
            self.motion_commands += moving
            key = (msg.mode, round(msg.velocity[0], 2), round(msg.velocity[1], 2), round(msg.yawSpeed, 2), round(msg.euler[1], 2))
            if key != self.last_command:
                self.last_command = key
                print("[%7.2f s] robot   %-11s vx %+.2f vy %+.2f yaw %+.2f pitch %+.2f" % (
                    self.elapsed(), MODES.get(msg.mode, str(msg.mode)), msg.velocity[0], msg.velocity[1],
                    msg.yawSpeed, msg.euler[1]), flush=True)

    def on_state(self, msg):
        with self.lock:
            if not self.states or self.states[-1] != msg.state:
                self.states.append(msg.state)
                print("[%7.2f s] state   %-11s (%s)" % (self.elapsed(), msg.state, msg.cause), flush=True)

    def summary(self):
        with self.lock:
            n = len(self.gestures)
            print("\n===== urgr demo summary =====")
            if n == 0:
                print("no GestureStamped received: is urgr_node running and the camera publishing?")
                return
            stamps = [m.header.stamp.to_sec() for _, m in self.gestures]
            span = max(stamps) - min(stamps)
            latencies = sorted(l for l, _ in self.gestures)
            counts = {}
            for _, m in self.gestures:
                counts[m.gesture_name] = counts.get(m.gesture_name, 0) + 1
            found = sum(1 for _, m in self.gestures if m.user_found)
            classified = sum(1 for _, m in self.gestures if m.probabilities)
            print("frames recognized : %d (%.1f Hz)" % (n, (n - 1) / span if span > 0 else float("nan")))
            print("user found in     : %d frames (%.0f%%)" % (found, 100.0 * found / n))
            print("classified        : %d frames%s" % (classified, "" if classified else " (no gesture classifier in models/)"))
            print("gestures          : " + ", ".join("%s %d" % kv for kv in sorted(counts.items())))
            print("latency stamp->msg: median %.0f ms, p95 %.0f ms" % (
                1000 * statistics.median(latencies), 1000 * latencies[int(0.95 * (len(latencies) - 1))]))
            if self.commands:
                print("robot commands    : %d streamed, %d with motion; states: %s" % (
                    self.commands, self.motion_commands, " -> ".join(self.states) or "-"))
            else:
                print("robot commands    : none (behaviour layer not running)")
            if self.labels is not None:
                frames = [self.frame_of_stamp.get(m.header.stamp.to_nsec()) for _, m in self.gestures]
                scored = [(m.gesture_name, self.labels[f]) for (_, m), f in zip(self.gestures, frames) if f in self.labels]
                if scored:
                    correct = sum(1 for got, want in scored if got == want)
                    print("accuracy vs labels: %.1f%% of %d labelled frames" % (100.0 * correct / len(scored), len(scored)))


def main():
    rospy.init_node("demo_monitor")
    monitor = DemoMonitor()
    rospy.on_shutdown(monitor.summary)
    rospy.spin()


if __name__ == "__main__":
    main()
