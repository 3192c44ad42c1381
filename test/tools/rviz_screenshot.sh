#!/usr/bin/env bash
# The rviz overlay under Xvfb: starts config/urgr.rviz on a live annotated photo, takes a screenshot
# and checks that the user's box colour (urgr::kUserBoxColor) is on screen.
#   test/tools/rviz_screenshot.sh EVAL_MODELS_DIR [SHOT.png]      (inside the catkin devel environment)
# Exit 0 pass, 1 fail, 77 skipped (Xvfb, rviz or imagemagick missing: URGR_DEPS_GUI=1 scripts/install_deps.sh).
set -uo pipefail
models=${1:?usage: rviz_screenshot.sh EVAL_MODELS_DIR [SHOT.png]}
shot=${2:-$(mktemp -d /tmp/urgr-rviz.XXXXXX)/rviz_overlay.png}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$(dirname "$shot")"
for tool in Xvfb rviz import; do
  if ! command -v "$tool" >/dev/null; then
    echo "rviz_screenshot: SKIPPED: $tool is not installed (URGR_DEPS_GUI=1 scripts/install_deps.sh)"
    exit 77
  fi
done
export ROS_HOME=${ROS_HOME:-$(mktemp -d /tmp/urgr-rviz-ros.XXXXXX)}
display=:$((90 + RANDOM % 9))
Xvfb "$display" -screen 0 1280x800x24 >/dev/null 2>&1 &
xvfb=$!
export DISPLAY=$display ROS_MASTER_URI=http://localhost:$((20000 + RANDOM % 10000))
roslaunch --port "${ROS_MASTER_URI##*:}" "$here/rviz_overlay.launch" eval_models:="$models" >"$ROS_HOME/rviz_launch.log" 2>&1 &
launch=$!
cleanup() { kill -INT "$launch" 2>/dev/null; wait "$launch" 2>/dev/null; kill "$xvfb" 2>/dev/null; }
trap cleanup EXIT
sleep "${URGR_RVIZ_WAIT:-15}"
if ! kill -0 "$launch" 2>/dev/null; then
  echo "rviz_screenshot: FAILED: the launch ended early; its log:"; tail -20 "$ROS_HOME/rviz_launch.log"; exit 1
fi
import -display "$display" -window root "$shot" || { echo "rviz_screenshot: FAILED: no screenshot"; exit 1; }
/usr/bin/python3 - "$shot" "$here/../../include/urgr/perception/annotate.hpp" <<'PY'
import re, sys
import cv2
import numpy as np
shot = cv2.imread(sys.argv[1])
b, g, r = (int(v) for v in re.search(r"kUserBoxColor\((\d+),\s*(\d+),\s*(\d+)\)", open(sys.argv[2]).read()).groups())
near = np.all(np.abs(shot.astype(int) - (b, g, r)) <= 40, axis=2)
count = int(near.sum())
print("rviz_screenshot: %d pixels of the user's box colour on screen (%s)" % (count, sys.argv[1]))
sys.exit(0 if count >= 100 else 1)
PY
status=$?
[[ $status == 0 ]] && echo "rviz_screenshot: passed" || echo "rviz_screenshot: FAILED: the box colour is not on screen (see $shot)"
exit $status
