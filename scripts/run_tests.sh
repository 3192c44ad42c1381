#!/usr/bin/env bash
# Every test of urgr: gtest and rostest through ctest, then the Python training tests.
# Exit status is non-zero when any test fails (catkin_make run_tests would exit 0: not used).
#   scripts/run_tests.sh [BUILD_DIR]
set -uo pipefail
build=${1:-build-urgr}
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
# The Python code runs as the packages training and scripts (python3 -m training.NAME): the
# repository goes first on the import path of every step.
export PYTHONPATH="$root${PYTHONPATH:+:$PYTHONPATH}"

# Tests must not touch the user's ~/.ros (logs, camera calibrations).
export ROS_HOME=$(mktemp -d /tmp/urgr-test-ros.XXXXXX)
trap 'rm -rf "$ROS_HOME"' EXIT
# Everything under test is on this machine: name it localhost, so that a host whose own name does
# not resolve (a fresh chroot, a container) still runs the rostests.
export ROS_HOSTNAME=localhost
export ROS_MASTER_URI=http://localhost:11311
if ! getent hosts localhost >/dev/null; then
  echo "run_tests: 'localhost' does not resolve; rostest needs it (add it to /etc/hosts)" >&2
  exit 1
fi

# A hung step must fail the run, not eat CI's 90 minutes: the Python steps run under timeout(1)
# (exit 124 = timed out); ctest has a limit per test.
failed=()
step() {  # step NAME COMMAND...: run, report, remember failures, go on
  local name=$1; shift
  echo "=== $name: $*"
  local start=$SECONDS
  if "$@"; then echo "=== $name: passed ($((SECONDS - start)) s)"; else echo "=== $name: FAILED ($((SECONDS - start)) s)"; failed+=("$name"); fi
}

step build-tests cmake --build "$build" --target tests -j2
rm -rf "$build/test_results"
step ctest bash -c "cd '$build' && ctest --output-on-failure --timeout 900"
if [[ -d "$build/test_results" ]]; then
  step catkin_test_results catkin_test_results "$build/test_results"
fi
for suite in training/tests training/synth/tests; do
  if [[ -d "$suite" ]]; then
    step "python:$suite" timeout --kill-after=30 900 /usr/bin/python3 -m unittest discover -s "$suite" -v
  fi
done
# A few steps of each trainer on a tiny generated set; the loss must fall and the export must load.
step smoke-training timeout --kill-after=30 1500 /usr/bin/python3 training/tests/smoke_train.py

if ((${#failed[@]})); then
  echo "run_tests: FAILED: ${failed[*]} ($SECONDS s)"
  exit 1
fi
echo "run_tests: all test steps passed ($SECONDS s)"
