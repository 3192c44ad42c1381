#!/usr/bin/env bash
# make demo: the whole graph on the embedded default clip, the simulated Go1, and a summary.
#   scripts/demo.sh [BUILD_DIR] [extra roslaunch args, e.g. rviz:=true]
set -eo pipefail
build=${1:-build-urgr}
shift || true
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"

# The rendered demo clip with ground truth when it exists, else a real street clip from opencv-doc.
clip_dir=test/fixtures/demo
if [[ -f "$clip_dir/labels.jsonl" ]]; then
  source_arg="$root/$(ls -d "$clip_dir"/frames 2>/dev/null || ls "$clip_dir"/*.avi | head -1)"
  labels_arg="$root/$clip_dir/labels.jsonl"
else
  source_arg=/usr/share/doc/opencv-doc/examples/data/vtest.avi
  labels_arg=""
  echo "demo: no rendered demo clip in $clip_dir yet; using opencv-doc's vtest.avi (real people, no gestures, no labels)"
fi
[[ -e "$source_arg" ]] || { echo "demo: clip $source_arg is missing (scripts/install_deps.sh installs opencv-doc)" >&2; exit 1; }

# The demo runs what models/ ships (models/recognizer.json); urgr_node says which stages are off.
args=()
if [[ -f models/hand_classifier.json ]] && grep -q '"hand_classifier_model": "hand_classifier.onnx"' models/recognizer.json; then
  /usr/bin/python3 - models/hand_classifier.json <<'PY' || true
import json, sys
e = json.load(open(sys.argv[1])).get("metrics", {}).get("evaluation", {})
c = e.get("classification", {})
if c.get("accuracy") is not None:
    print(f"demo: these models are EXPERIMENTAL: {100 * c['accuracy']:.1f}% on the held-out synthetic "
          f"{e.get('split', '?')} split ({c.get('count', '?')} samples), never measured on real people (models/README.md)")
PY
fi

# shellcheck disable=SC1091
source "$build/devel/setup.bash"
export ROS_HOME=${ROS_HOME:-$(mktemp -d /tmp/urgr-demo-ros.XXXXXX)}
# roslaunch advertises this machine by its hostname; where that name does not resolve, use localhost.
if [[ -z "${ROS_HOSTNAME:-}${ROS_IP:-}" ]] && ! getent hosts "$(hostname)" >/dev/null; then
  export ROS_HOSTNAME=localhost
fi
echo "demo: roslaunch urgr demo.launch source:=$source_arg ${args[*]} $*"
exec roslaunch urgr demo.launch source:="$source_arg" labels:="$labels_arg" "${args[@]}" "$@"
