#!/usr/bin/env bash
# The running graph at camera rate: camera_node (looping the demo clip at RATE Hz) into urgr_node, and
# scripts/measure_graph.py counting frames, gestures and stamp-to-gesture latency for SECONDS.
#   scripts/measure_graph.sh [BUILD_DIR] [SECONDS=30] [RATE=30] [extra recognizer.launch args, e.g. nodelets:=true]
# URGR_MODELS=DIR takes the nets from DIR instead of models/ (e.g. make_test_models.py --default-architecture).
# The gesture classifier is DIR's gvit.onnx, else its hand stage (hand_locator.onnx + hand_classifier.onnx),
# as the tools choose. The person search schedule: e.g. async_search:=true detect_every:=1, or detect_every:=1.
# URGR_AUTOGROUP_NICE=N (e.g. -19, as root) sets the autogroup nice of the graph's sessions (below).
# Prints each graph process's CPU share over the measurement (cpu_percent NAME %, 100 = one core), then
# measure_graph.py's table and JSON line.
set -eo pipefail
build=${1:-build-urgr}; seconds=${2:-30}; rate=${3:-30}
shift $(( $# < 3 ? $# : 3 )) || true
if [[ -n "${URGR_AUTOGROUP_NICE:-}" ]] && ! { [[ "$URGR_AUTOGROUP_NICE" =~ ^-?[0-9]+$ ]] &&
     (( URGR_AUTOGROUP_NICE >= -20 && URGR_AUTOGROUP_NICE <= 19 )); }; then
  echo "measure_graph.sh: URGR_AUTOGROUP_NICE must be an integer in -20..19, got '$URGR_AUTOGROUP_NICE'" >&2
  exit 2
fi
root=$(cd "$(dirname "$0")/.." && pwd)
# shellcheck disable=SC1091
source "$root/$build/devel/setup.bash" 2>/dev/null || source "$build/devel/setup.bash"
export ROS_HOME=${ROS_HOME:-$(mktemp -d /tmp/urgr-graph-ros.XXXXXX)}
models=${URGR_MODELS:-$root/models}
args=(models_dir:="$models")
roslaunch urgr recognizer.launch source:="$root/test/fixtures/demo/frames" loop:=true rate:="$rate" \
  "${args[@]}" "$@" > "$ROS_HOME/graph.log" 2>&1 &
launch=$!
trap 'kill -INT $launch 2>/dev/null; wait $launch 2>/dev/null' EXIT
# Until urgr_node (or its nodelet) has loaded its models and advertises its gestures.
for _ in $(seq 120); do rostopic list 2>/dev/null | grep -qx /urgr/gesture && break; sleep 0.5; done
# CPU of each process of the graph while it is measured (where the cores go besides urgr_node):
# utime + stime ticks from /proc/PID/stat before and after, the measuring node's from its exit.
graph_ticks() {
  local pids=("$launch") i=0
  while (( i < ${#pids[@]} )); do pids+=($(pgrep -P "${pids[i]}")); i=$((i + 1)); done
  for pid in "${pids[@]}"; do awk '{print $1, $2, $14 + $15}' "/proc/$pid/stat" 2>/dev/null || true; done
}
if [[ -n "${URGR_AUTOGROUP_NICE:-}" ]]; then
  # With autogroup scheduling (/proc/sys/kernel/sched_autogroup_enabled), nice ranks processes within one
  # session only, and roslaunch starts each node in a session of its own: a nice-19 job elsewhere still
  # takes a group's share. This sets the nice of the nodes' sessions and of this script's (the measuring node).
  for pid in $$ $(graph_ticks | cut -d' ' -f1); do
    [[ -e "/proc/$pid" ]] || continue
    echo "$URGR_AUTOGROUP_NICE" 2>/dev/null > "/proc/$pid/autogroup" || {
      echo "measure_graph.sh: cannot set the autogroup nice of pid $pid to $URGR_AUTOGROUP_NICE (root and" \
           "autogroup scheduling needed)" >&2; exit 1; }
  done
fi
before=$(graph_ticks); start_ns=$(date +%s%N)
# As nodelets the recognizer lives in the manager's process: its peak RSS is the manager's.
rss_node=/urgr
for arg in "$@"; do [[ "$arg" == "nodelets:=true" ]] && rss_node=/urgr_manager; done
/usr/bin/time -f "measure_graph.py %U %S" -o "$ROS_HOME/measure.cpu" \
  rosrun urgr measure_graph.py _duration:="$seconds" _rss_node:="$rss_node" > "$ROS_HOME/measure.out"
after=$(graph_ticks); wall=$(( ($(date +%s%N) - start_ns) / 1000000 ))
hz=$(getconf CLK_TCK)
awk -v wall_ms="$wall" -v hz="$hz" 'FNR == NR { t[$1] = $3; next }
  { used = $3 - ($1 in t ? t[$1] : 0); printf "cpu_percent %-14s %5.1f\n", substr($2, 2, length($2) - 2), 100 * used / hz / (wall_ms / 1000) }' \
  <(echo "$before") <(echo "$after")
awk -v wall_ms="$wall" '{ printf "cpu_percent %-14s %5.1f\n", $1, 100 * ($2 + $3) / (wall_ms / 1000) }' "$ROS_HOME/measure.cpu"
cat "$ROS_HOME/measure.out"  # its JSON line stays the last line
