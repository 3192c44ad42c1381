#!/usr/bin/env bash
# make demo, shortened: the demo clip through the whole graph at 30 Hz must end by itself with its
# summary, having recognized frames, and (with a gesture classifier in models/) an accuracy against
# the clip's labels of at least DEMO_MIN_ACCURACY percent (40). Catches a launch file or script that
# no longer starts, and a scoring or classifier path that went wrong.
#   test/tools/demo_smoke.sh BUILD_DIR
set -uo pipefail
build=${1:?usage: demo_smoke.sh BUILD_DIR}
root=$(cd "$(dirname "$0")/../.." && pwd)
log=$(mktemp /tmp/urgr-demo-smoke.XXXXXX.log)
export ROS_HOME=$(mktemp -d /tmp/urgr-demo-smoke-ros.XXXXXX)
timeout 240 "$root/scripts/demo.sh" "$build" rate:=30 > "$log" 2>&1
status=$?
if ! grep -q "===== urgr demo summary =====" "$log" || ! grep -qE "^frames recognized : [1-9]" "$log"; then
  echo "demo_smoke: no summary with recognized frames (demo exit $status); log $log:"
  tail -40 "$log"
  exit 1
fi
if grep -q "process has died" "$log"; then
  echo "demo_smoke: a node died during the demo; log $log:"
  grep -B2 -A8 "process has died" "$log" | head -40
  exit 1
fi
# With a labelled clip and a gesture classifier, the summary must score the recognitions, and well
# above chance (1/6): a monitor that matched gestures to the wrong frames scored 18.6% where the
# recognizer was right on 83%.
if grep -q "^classified        : [1-9]" "$log" && [[ -f "$root/test/fixtures/demo/labels.jsonl" ]]; then
  accuracy=$(sed -n 's/^accuracy vs labels: \([0-9.]*\)%.*/\1/p' "$log")
  scored=$(sed -n 's/^accuracy vs labels: .* of \([0-9]*\) labelled frames/\1/p' "$log")
  # Fewer than 10 scored frames (a very loaded machine) say too little to judge: 2 of 4 right is chance.
  if [[ -n "$accuracy" && "${scored:-0}" -lt 10 ]]; then
    echo "demo_smoke: only ${scored:-0} frames scored; the accuracy floor is not checked"
  elif [[ -z "$accuracy" ]] || ! awk -v a="$accuracy" -v floor="${DEMO_MIN_ACCURACY:-40}" 'BEGIN { exit !(a >= floor) }'; then
    echo "demo_smoke: accuracy vs labels '${accuracy:-missing}' is below ${DEMO_MIN_ACCURACY:-40}%; log $log:"
    sed -n '/===== urgr demo summary =====/,$p' "$log" | head -20
    exit 1
  fi
fi
sed -n '/===== urgr demo summary =====/,/accuracy vs labels/p' "$log"
rm -rf "$ROS_HOME" "$log"
