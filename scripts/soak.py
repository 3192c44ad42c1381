#!/usr/bin/python3
"""Soak monitor, run by scripts/soak.sh next to the demo graph: every sample period it reads
the RSS of every ROS node (its pid from the node's XML-RPC API, VmRSS from /proc), the gesture rate and
latency (receipt minus the frame's stamp, and the recognizer's own total_ms), and the log lines per node
from /rosout_agg; at the end it reports RSS growth per node, rate/latency over time and log storms.

  /usr/bin/python3 scripts/soak.py --minutes M [--sample-seconds S] [--out DIR]
Exit status 1 when a node died, RSS grew more than --max-growth-mb, or a node logged a storm.
"""
import argparse
import collections
import csv
import json
import os
import sys
import threading
import time
import xmlrpc.client

import rosgraph
import rospy
from rosgraph_msgs.msg import Log
from urgr.msg import GestureStamped

STORM_LINES_PER_MINUTE = 60  # one node logging more than this is a storm (throttled logs stay far below)


class Monitor:
    def __init__(self):
        self.lock = threading.Lock()
        self.gestures = []  # (wall receipt, stamp, total_ms, gesture id)
        self.logs = collections.Counter()  # (node, level) -> count in the current sample
        self.log_texts = collections.Counter()
        rospy.Subscriber("urgr/gesture", GestureStamped, self.on_gesture, queue_size=100)
        rospy.Subscriber("/rosout_agg", Log, self.on_log, queue_size=1000)

    def on_gesture(self, msg):
        with self.lock:
            self.gestures.append((time.time(), msg.header.stamp.to_sec(), msg.timings.total_ms, msg.gesture))

    def on_log(self, msg):
        if msg.name == rospy.get_name():
            return
        with self.lock:
            self.logs[msg.name] += 1
            self.log_texts[(msg.name, msg.level, msg.msg[:100])] += 1

    def take(self):
        with self.lock:
            gestures, logs = self.gestures, self.logs
            self.gestures, self.logs = [], collections.Counter()
        return gestures, logs


def node_pids():
    """pid of every node registered with the master (from each node's own XML-RPC getPid)."""
    master = rosgraph.Master(rospy.get_name())
    names = set()
    for group in master.getSystemState():
        for _topic, members in group:
            names.update(members)
    pids = {}
    for node in sorted(names - {rospy.get_name()}):
        try:
            pids[node] = xmlrpc.client.ServerProxy(master.lookupNode(node)).getPid(rospy.get_name())[2]
        except Exception:  # a node that went away between the two calls
            continue
    return pids


def rss_mb(pid):
    try:
        with open("/proc/%d/status" % pid) as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def percentile(values, q):
    values = sorted(values)
    return values[min(len(values) - 1, int(q * len(values)))] if values else float("nan")


def slope_per_hour(points):
    """Least-squares slope of (minutes, MB) in MB per hour."""
    if len(points) < 2:
        return 0.0
    n = len(points)
    mx = sum(p[0] for p in points) / n
    my = sum(p[1] for p in points) / n
    sxx = sum((p[0] - mx) ** 2 for p in points)
    return 60.0 * sum((p[0] - mx) * (p[1] - my) for p in points) / sxx if sxx else 0.0


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--minutes", type=float, default=60.0)
    parser.add_argument("--sample-seconds", type=float, default=60.0)
    parser.add_argument("--warmup-seconds", type=float, default=30.0, help="graph start-up, not sampled")
    parser.add_argument("--max-growth-mb", type=float, default=50.0)
    parser.add_argument("--out", default="soak_report")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rospy.init_node("soak_monitor", disable_signals=True)
    monitor = Monitor()
    time.sleep(args.warmup_seconds)
    monitor.take()

    start = time.time()
    samples = []  # one dict per sample
    rss = collections.defaultdict(list)  # node -> [(minutes, MB)]
    first_pids = node_pids()
    died = set()
    with open(os.path.join(args.out, "samples.csv"), "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["minute", "node", "rss_mb", "gestures_per_s", "latency_ms_p50", "latency_ms_p95",
                         "recognizer_ms_p50", "log_lines"])
        while time.time() - start < args.minutes * 60:
            time.sleep(min(args.sample_seconds, max(0.0, args.minutes * 60 - (time.time() - start))))
            minute = (time.time() - start) / 60.0
            gestures, logs = monitor.take()
            latency = [1000 * (w - s) for (w, s, _t, _g) in gestures]
            total = [t for (_w, _s, t, _g) in gestures]
            sample = {"minute": round(minute, 2), "gestures_per_s": round(len(gestures) / args.sample_seconds, 2),
                      "latency_ms_p50": round(percentile(latency, 0.5), 1), "latency_ms_p95": round(percentile(latency, 0.95), 1),
                      "recognizer_ms_p50": round(percentile(total, 0.5), 1), "log_lines": dict(logs), "rss_mb": {}}
            for node, pid in node_pids().items():  # a node that starts late joins here
                first_pids.setdefault(node, pid)
            for node, pid in first_pids.items():
                mb = rss_mb(pid)
                if mb is None:
                    died.add(node)
                    continue
                rss[node].append((minute, mb))
                sample["rss_mb"][node] = round(mb, 1)
                writer.writerow([sample["minute"], node, round(mb, 1), sample["gestures_per_s"], sample["latency_ms_p50"],
                                 sample["latency_ms_p95"], sample["recognizer_ms_p50"], logs.get(node, 0)])
            f.flush()
            samples.append(sample)
            print("soak: %5.1f min  %5.2f gestures/s  latency p50 %6.1f ms p95 %6.1f ms  RSS %s" % (
                minute, sample["gestures_per_s"], sample["latency_ms_p50"], sample["latency_ms_p95"],
                " ".join("%s=%.0fMB" % (n.split("/")[-1], m) for n, m in sorted(sample["rss_mb"].items()))), flush=True)

    rates = [s["gestures_per_s"] for s in samples]
    per_minute = args.sample_seconds / 60.0
    storms = {}
    for sample in samples:
        for node, count in sample["log_lines"].items():
            if count / per_minute > STORM_LINES_PER_MINUTE:
                storms[node] = max(storms.get(node, 0), round(count / per_minute))
    growth = {}
    for node, points in rss.items():
        growth[node] = {"first_mb": round(points[0][1], 1), "last_mb": round(points[-1][1], 1),
                        "max_mb": round(max(p[1] for p in points), 1),
                        "growth_mb": round(points[-1][1] - points[0][1], 1),
                        "slope_mb_per_hour": round(slope_per_hour(points), 1)}
    levels = {Log.DEBUG: "DEBUG", Log.INFO: "INFO", Log.WARN: "WARN", Log.ERROR: "ERROR", Log.FATAL: "FATAL"}
    top_lines = [{"node": n, "level": levels.get(l, l), "text": t, "count": c}
                 for (n, l, t), c in monitor.log_texts.most_common(8)]
    report = {"minutes": round((time.time() - start) / 60.0, 2), "sample_seconds": args.sample_seconds,
              "nodes": sorted(first_pids), "died": sorted(died), "rss": growth, "log_storms": storms,
              "top_log_lines": top_lines, "samples": samples}
    with open(os.path.join(args.out, "report.json"), "w") as f:
        json.dump(report, f, indent=2)

    print("\nsoak: %.1f min, %d samples every %.0f s" % (report["minutes"], len(samples), args.sample_seconds))
    print("| node | RSS first (MB) | last | max | growth | slope (MB/h) |\n|---|---|---|---|---|---|")
    for node, g in sorted(growth.items()):
        print("| %s | %.1f | %.1f | %.1f | %+.1f | %+.1f |" % (node, g["first_mb"], g["last_mb"], g["max_mb"],
                                                           g["growth_mb"], g["slope_mb_per_hour"]))
    lat = [s["latency_ms_p50"] for s in samples]
    if samples:
        print("gesture rate %.2f..%.2f /s; latency p50 %.1f ms (first sample) -> %.1f ms (last)" % (
            min(rates), max(rates), lat[0], lat[-1]))
    print("log storms (> %d lines/min from one node): %s" % (STORM_LINES_PER_MINUTE, storms or "none"))
    print("most repeated log lines:")
    for w in top_lines:
        print("  x%d %s %s: %s" % (w["count"], w["level"], w["node"], w["text"]))
    print("nodes that died: %s" % (sorted(died) or "none"))
    print("report: %s" % os.path.abspath(args.out))
    if not any(rates):
        print("soak: FAILED: no gesture was published during the run (the graph is not running)")
    bad = died or storms or not any(rates) or any(g["growth_mb"] > args.max_growth_mb for g in growth.values())
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
