#!/usr/bin/env bash
# urgr_bench on the demo clip for each hand-stage pair given, back to back, RUNS times, in the two
# schedules of docs/BENCHMARKS.md (the node default, config/recognizer.yaml: a search every 3rd frame,
# 2 OpenCV threads; and config/recognizer_realtime.yaml: the asynchronous search at 30 Hz, offered every
# 10th frame at nice 5, the mirror read off, 1 OpenCV thread), one summary line per run: frames/s, CPU
# ms per frame, peak RSS, load, user recall, and median / p95 ms of hand_loc, hand_cls, pose, latency
# and search. THREADS=N runs both schedules at N OpenCV threads instead.
#   scripts/bench_hand_pairs.sh [BUILD_DIR] DIR [DIR ...]     (each DIR holds hand_locator.* + hand_classifier.*)
#   e.g. scripts/bench_hand_pairs.sh build-urgr models/single_locator models
# A DIR with a recognizer.json runs as that manifest says (--models DIR: the shipped one adds its hand
# quick read); one without, as the pair of files it holds. HAND_QUICK_READ=off passes --hand-quick-read off.
# RUNS=N (default 2), FRAMES=N (default 288). Run on a quiet machine: another job beside it moves every number.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:?usage: scripts/bench_hand_pairs.sh [BUILD_DIR] DIR [DIR ...]}
if [[ -d "$build/devel/lib/urgr" ]]; then shift; else build="build-urgr"; fi
[[ $# -ge 1 ]] || { echo "bench_hand_pairs: no model folder given" >&2; exit 2; }
bench="$build/devel/lib/urgr/urgr_bench"
[[ -x "$bench" ]] || { echo "bench_hand_pairs: $bench not built (make build)" >&2; exit 2; }
summary() {
  tail -1 | /usr/bin/python3 -c '
import json, sys
d = json.loads(sys.stdin.read()); s = d["stages"]
q = d.get("hand_quick_read", {})
quick = " quick read answered %d passed on %d" % (q["answered"], q["passed_on"]) if q.get("answered", 0) + q.get("passed_on", 0) else ""
print("  fps %.1f cpu %.0f ms rss %.0f MB load %.2f recall %.3f " % (d["fps"], d["cpu_ms_per_frame"], d["peak_rss_mb"],
                                                                   d["loadavg_start"], d["user_recall"])
      + " ".join("%s %.1f/%.1f" % (k, s[k]["median_ms"], s[k]["p95_ms"]) for k in ("hand_loc", "hand_cls", "pose", "latency", "search"))
      + " hand_loc mean %.1f" % s["hand_loc"]["mean_ms"] + quick)'
}
for run in $(seq "${RUNS:-2}"); do
  for dir in "$@"; do
    if [[ -f "$dir/recognizer.json" ]]; then
      pair=(--models "$dir")
    else
      pair=(--hand-locator "$dir/hand_locator.onnx" --hand-classifier "$dir/hand_classifier.onnx")
    fi
    [[ -n "${HAND_QUICK_READ:-}" ]] && pair+=(--hand-quick-read "$HAND_QUICK_READ")
    common=(--dataset test/fixtures/demo --frames "${FRAMES:-288}" "${pair[@]}")
    echo "== run $run, $dir: node default (--threads ${THREADS:-2} --pipelined --detect-every 3 --tiles-tracked 0)"
    "$bench" "${common[@]}" --threads "${THREADS:-2}" --pipelined --detect-every 3 --tiles-tracked 0 2>/dev/null | summary
    echo "== run $run, $dir: realtime (--threads ${THREADS:-1} --async --rate 30 --detect-every 10 --search-nice 5 --tiles-tracked 0 --hand-mirror-read off)"
    "$bench" "${common[@]}" --threads "${THREADS:-1}" --async --rate 30 --detect-every 10 --search-nice 5 --tiles-tracked 0 \
      --hand-mirror-read off 2>/dev/null | summary
  done
done
