#!/usr/bin/env bash
# The one place that lists what urgr needs from Debian. Idempotent: installs only what is missing.
#   scripts/install_deps.sh            runtime + build + test + training packages
#   URGR_DEPS_GUI=1 scripts/install_deps.sh   also rviz, image_view, Xvfb (for the overlay test / rviz)
#   URGR_DEPS_SYNTH=1 scripts/install_deps.sh also the photo backdrops and clutter textures of training/synth (~560 MB)
#   URGR_DEPS_FUZZ=1 scripts/install_deps.sh  also clang + libFuzzer runtime (scripts/fuzz.sh)
set -euo pipefail

# Build, run and test the ROS 1 package. Debian's ROS packages need no /opt/ros; rosbash is only a
# Recommends of ros-core (rosrun), python3-* message packages make rostopic echo work, and without
# libgtest-dev catkin skips the gtests.
ROS_PACKAGES=(
  ros-core-dev libroslib-dev python3-rostest rosbash libgtest-dev g++ cmake make
  libimage-transport-dev libcv-bridge-dev libtf2-ros-dev libtf2-geometry-msgs-dev
  libcamera-info-manager-dev python3-sensor-msgs python3-tf2-msgs python3-tf2-ros python3-geometry-msgs
  python3-nav-msgs python3-std-srvs python3-visualization-msgs libstd-srvs-dev
  libnav-msgs-dev libvisualization-msgs-dev
  libnodeletlib-dev libnodelet-dev libnodeletlib-tools
  librosbag-dev python3-rosbag
  libopencv-dev libeigen3-dev libyaml-cpp-dev nlohmann-json3-dev
)
# Training, export and the Python side of the tests (all run on /usr/bin/python3).
PYTHON_PACKAGES=(
  python3-torch python3-torchvision python3-onnx python3-opencv python3-numpy python3-tqdm
  python3-matplotlib python3-yaml
  # OpenBLAS as the system BLAS: Debian's torch otherwise runs its matmuls on the reference BLAS (~20x slower)
  libopenblas0-openmp
  # real photos of people for the detector tests (test/tools/fetch_test_images.sh)
  python3-skimage opencv-doc
)
GUI_PACKAGES=(rviz ros-image-view libimage-view-dev xvfb imagemagick)
# Photo backdrops and clutter textures read at generation time by training/synth (licence per photo in its labels).
SYNTH_PACKAGES=(lomiri-wallpapers-16.04 plasma-workspace-wallpapers mate-backgrounds opencv-doc enlightenment-data)
# libFuzzer targets of fuzz/ (clang's -fsanitize=fuzzer runtime is in libclang-rt-14-dev).
FUZZ_PACKAGES=(clang libclang-rt-14-dev)

wanted=("${ROS_PACKAGES[@]}" "${PYTHON_PACKAGES[@]}")
if [[ "${URGR_DEPS_GUI:-0}" == 1 ]]; then wanted+=("${GUI_PACKAGES[@]}"); fi
if [[ "${URGR_DEPS_SYNTH:-0}" == 1 ]]; then wanted+=("${SYNTH_PACKAGES[@]}"); fi
if [[ "${URGR_DEPS_FUZZ:-0}" == 1 ]]; then wanted+=("${FUZZ_PACKAGES[@]}"); fi

missing=()
for pkg in "${wanted[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if ((${#missing[@]} == 0)); then
  echo "install_deps: all ${#wanted[@]} packages present"
  exit 0
fi
echo "install_deps: installing ${#missing[@]} missing packages: ${missing[*]}"
SUDO=""
if [[ $(id -u) != 0 ]]; then SUDO=sudo; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
