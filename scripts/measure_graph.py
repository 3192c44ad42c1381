#!/usr/bin/python3
"""Measures the running graph: how many camera frames got a GestureStamped, the gesture
rate, the latency from image stamp to GestureStamped arrival (median, p95), how many gestures had
the user, and the recognizer process's peak RSS (~rss_node, default /urgr; /urgr_manager with nodelets).

  scripts/measure_graph.sh [BUILD] [SECONDS] [RATE]   starts camera_node + urgr_node and runs this node
  rosrun urgr measure_graph.py _duration:=30           against a graph that is already running

Frames are counted on camera/camera_info (the images' own stamps, not the images). Prints a table and,
last, one JSON line.
"""
import json
import statistics
import threading
import xmlrpc.client

import rosgraph
import rosnode
import rospy
from sensor_msgs.msg import CameraInfo

from urgr.msg import GestureStamped


def percentile(values, q):
    values = sorted(values)
    return values[min(len(values) - 1, int(round(q * (len(values) - 1))))] if values else float("nan")


def peak_rss_mb(node):
    """VmHWM of the process running `node`, or None when it cannot be asked (not running, elsewhere)."""
    try:
        uri = rosnode.get_api_uri(rosgraph.Master(rospy.get_name()), node, skip_cache=True)
        _, _, pid = xmlrpc.client.ServerProxy(uri).getPid(rospy.get_name())
        with open("/proc/%d/status" % pid) as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, TypeError, xmlrpc.client.Error, rosnode.ROSNodeIOException):
        pass
    return None


def main():
    rospy.init_node("measure_graph")
    duration = rospy.get_param("~duration", 30.0)
    warmup = rospy.get_param("~warmup", 5.0)
    lock = threading.Lock()
    frames, gestures, with_user = {}, {}, set()
    state = {"recording": False}

    def on_frame(msg):
        with lock:
            if state["recording"]:
                frames[msg.header.stamp] = rospy.Time.now()

    def on_gesture(msg):
        with lock:
            if state["recording"]:
                gestures[msg.header.stamp] = (rospy.Time.now() - msg.header.stamp).to_sec()
                if msg.user_found:
                    with_user.add(msg.header.stamp)

    # The frames are counted by their camera_info, which camera_node publishes with each image's own
    # header: subscribing to the images themselves cost ~30 % of a core (deserialising 900 KB frames),
    # CPU the graph under test then lacked.
    rospy.Subscriber("camera/camera_info", CameraInfo, on_frame, queue_size=100)
    rospy.Subscriber("urgr/gesture", GestureStamped, on_gesture, queue_size=100)
    rospy.sleep(warmup)
    with lock:
        state["recording"] = True
    start = rospy.Time.now()
    rospy.sleep(duration)
    with lock:
        state["recording"] = False
    rospy.sleep(1.0)  # answers to the last frames are still on their way
    span = (rospy.Time.now() - start).to_sec() - 1.0
    with lock:
        answered = [s for s in frames if s in gestures]
        latencies = [gestures[s] for s in answered]
        result = {
            "duration_s": span,
            "camera_frames": len(frames),
            "camera_hz": len(frames) / span,
            "gestures": len(gestures),
            "gesture_hz": len(gestures) / span,
            "frames_answered": len(answered),
            "frames_dropped": len(frames) - len(answered),
            "latency_median_ms": 1000 * statistics.median(latencies) if latencies else None,
            "latency_p95_ms": 1000 * percentile(latencies, 0.95) if latencies else None,
            "gestures_with_user": len(with_user),
            "with_user_fraction": len(with_user) / len(gestures) if gestures else None,
        }
    result["peak_rss_mb"] = peak_rss_mb(rospy.get_param("~rss_node", "/urgr"))
    for key, value in result.items():
        print("%-18s %s" % (key, "%.1f" % value if isinstance(value, float) else value))
    print(json.dumps(result))


if __name__ == "__main__":
    main()
