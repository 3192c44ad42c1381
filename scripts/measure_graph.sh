#!/usr/bin/env bash
# The running graph at camera rate: camera_node (looping the demo clip at RATE Hz) into urgr_node, and
# scripts/measure_graph.py counting frames, gestures and stamp-to-gesture latency for SECONDS.
#   scripts/measure_graph.sh [BUILD_DIR] [SECONDS=30] [RATE=30] [extra recognizer.launch args, e.g. nodelets:=true]
# URGR_MODELS=DIR takes the nets from DIR instead of models/ (e.g. make_test_models.py --default-architecture).
# The gesture classifier is DIR's gvit.onnx, else its hand stage (hand_locator.onnx + hand_classifier.onnx),
# as the tools choose. The person search schedule: e.g. async_search:=true detect_every:=1, or detect_every:=1.
# Prints each graph process's CPU share over the measurement (cpu_percent NAME %, 100 = one core), then
# measure_graph.py's table and JSON line.
set -eo pipefail
build=${1:-build-urgr}; seconds=${2:-30}; rate=${3:-30}
shift $(( $# < 3 ? $# : 3 )) || true
root=$(cd "$(dirname "$0")/.." && pwd)
# shellcheck disable=SC1091
source "$root/$build/devel/setup.bash" 2>/dev/null || source "$build/devel/setup.bash"
export ROS_HOME=${ROS_HOME:-$(mktemp -d /tmp/urgr-graph-ros.XXXXXX)}
models=${URGR_MODELS:-$root/models}
args=()
stages="detector_model:person_detector.onnx hqnet_model:hqnet.onnx classifier_model:gvit.onnx"
if [[ ! -f "$models/gvit.onnx" && -f "$models/hand_locator.onnx" && -f "$models/hand_classifier.onnx" ]]; then
  stages+=" hand_locator_model:hand_locator.onnx hand_classifier_model:hand_classifier.onnx"
fi
for stage in $stages; do
  IFS=: read -r arg file <<<"$stage"
  [[ -f "$models/$file" ]] && args+=("$arg:=$models/$file") || args+=("$arg:=none")
done
roslaunch urgr recognizer.launch source:="$root/test/fixtures/demo/frames" loop:=true rate:="$rate" \
  "${args[@]}" "$@" > "$ROS_HOME/graph.log" 2>&1 &
launch=$!
trap 'kill -INT $launch 2>/dev/null; wait $launch 2>/dev/null' EXIT
for _ in $(seq 60); do rostopic list >/dev/null 2>&1 && break; sleep 0.5; done
# CPU of each process of the graph while it is measured (where the cores go besides urgr_node):
# utime + stime ticks from /proc/PID/stat before and after, the measuring node's from its exit.
graph_ticks() {
  local pids=("$launch") i=0
  while (( i < ${#pids[@]} )); do pids+=($(pgrep -P "${pids[i]}")); i=$((i + 1)); done
  for pid in "${pids[@]}"; do awk '{print $1, $2, $14 + $15}' "/proc/$pid/stat" 2>/dev/null || true; done
}
before=$(graph_ticks); start_ns=$(date +%s%N)
/usr/bin/time -f "measure_graph.py %U %S" -o "$ROS_HOME/measure.cpu" \
  rosrun urgr measure_graph.py _duration:="$seconds" > "$ROS_HOME/measure.out"
after=$(graph_ticks); wall=$(( ($(date +%s%N) - start_ns) / 1000000 ))
hz=$(getconf CLK_TCK)
awk -v wall_ms="$wall" -v hz="$hz" 'FNR == NR { t[$1] = $3; next }
  { used = $3 - ($1 in t ? t[$1] : 0); printf "cpu_percent %-14s %5.1f\n", substr($2, 2, length($2) - 2), 100 * used / hz / (wall_ms / 1000) }' \
  <(echo "$before") <(echo "$after")
awk -v wall_ms="$wall" '{ printf "cpu_percent %-14s %5.1f\n", $1, 100 * ($2 + $3) / (wall_ms / 1000) }' "$ROS_HOME/measure.cpu"
cat "$ROS_HOME/measure.out"  # its JSON line stays the last line
