#!/usr/bin/env bash
# make demo, shortened: the demo clip through the whole graph at 30 Hz must end by itself with its
# summary, having recognized frames. Catches a launch file or script that no longer starts.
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
sed -n '/===== urgr demo summary =====/,/accuracy vs labels/p' "$log"
rm -rf "$ROS_HOME" "$log"
