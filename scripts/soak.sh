#!/usr/bin/env bash
# Soak test: the demo graph (camera on the looping demo clip, recognizer with the shipped
# models, behaviour node, simulated Go1) for a bounded time, monitored by scripts/soak.py: RSS of every
# node each sample, gesture rate and latency over time, RSS growth and log storms at the end.
#   scripts/soak.sh [BUILD_DIR (default build-urgr)] [MINUTES (default 60)] [SAMPLE_SECONDS (default 60)]
# Run by hand (not in make test); the report lands in BUILD_DIR/soak_report/.
set -eo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build-urgr}
minutes=${2:-60}
sample=${3:-60}
[[ -f $build/devel/setup.bash ]] || { echo "soak: $build/devel/setup.bash missing: build first" >&2; exit 2; }
clip=$root/test/fixtures/demo/frames
[[ -d $clip ]] || clip=/usr/share/doc/opencv-doc/examples/data/vtest.avi
# shellcheck disable=SC1091
source "$build/devel/setup.bash"
export ROS_HOME=$(mktemp -d /tmp/urgr-soak-ros.XXXXXX)
port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("localhost",0)); print(s.getsockname()[1])')
export ROS_MASTER_URI=http://localhost:$port
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill -INT "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  mkdir -p "$build/soak_report"
  rm -rf "$build/soak_report/logs"
  cp -r "$ROS_HOME" "$build/soak_report/logs" 2>/dev/null || true  # every node's output, for the report
  rm -rf "$ROS_HOME"
}
trap cleanup EXIT
echo "soak: $minutes min on $clip (master $ROS_MASTER_URI, logs in $ROS_HOME)"
nice -n 10 roscore -p "$port" >"$ROS_HOME/roscore.out" 2>&1 & pids+=($!)
for _ in $(seq 100); do rosparam get /run_id >/dev/null 2>&1 && break; sleep 0.3; done
# camera + recognizer as recognizer.launch starts them, but by rosrun: roslaunch cannot pass an empty
# model path (an empty "arg:=" keeps the default), and a model missing from models/ must switch its
# stage off, as in make demo.
rosparam load "$root/config/camera.yaml" /camera
rosparam set /camera/source "$clip"
rosparam set /camera/loop true
rosparam set /camera/rate 10.0
rosparam set /camera/exit_at_end false
rosparam load "$root/config/recognizer.yaml" /urgr
for stage in detector_model:person_detector.onnx hqnet_model:hqnet.onnx classifier_model:gvit.onnx; do
  file=$root/models/${stage#*:}
  if [[ -f $file ]]; then rosparam set "/urgr/${stage%%:*}" "$file"
  else rosparam set "/urgr/${stage%%:*}" '""'; echo "soak: models/${stage#*:} is missing: that stage is off"; fi
done
nice -n 10 rosrun urgr camera_node __name:=camera >"$ROS_HOME/camera.out" 2>&1 & pids+=($!)
nice -n 10 rosrun urgr urgr_node __name:=urgr >"$ROS_HOME/urgr.out" 2>&1 & pids+=($!)
nice -n 10 roslaunch urgr behavior.launch simulate:=true start_enabled:=true >"$ROS_HOME/behavior.out" 2>&1 & pids+=($!)
status=0
nice -n 10 /usr/bin/python3 "$root/scripts/soak.py" --minutes "$minutes" --sample-seconds "$sample" \
  --out "$build/soak_report" || status=$?
exit $status
