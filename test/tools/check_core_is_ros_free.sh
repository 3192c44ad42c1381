#!/usr/bin/env bash
# The core library must build without ROS: fail when a ROS header is included from it.
set -euo pipefail
root=${1:?usage: check_core_is_ros_free.sh SOURCE_DIR}
mapfile -t files < <(find "$root/include/urgr" "$root/src/core" -type f \
  \( -name '*.hpp' -o -name '*.cpp' -o -name '*.def' \) | sort)
hits=$(grep -nE '#include *[<"](ros/|ros\.h|std_msgs|sensor_msgs|geometry_msgs|cv_bridge|image_transport|tf2|nodelet|urgr/[A-Z])' \
  "${files[@]}" || true)
if [[ -n "$hits" ]]; then
  echo "ROS headers in the core library (move this code to src/urgr_ros/ or src/nodes/):"
  echo "$hits"
  exit 1
fi
echo "core is ROS-free: ${#files[@]} files checked"
