#!/usr/bin/env bash
# Faults against the running graph with the simulated Go1: prints a table of each fault, what
# the robot did (measured) and what was logged. Needs a built tree (make build or cmake --build BUILD).
#   scripts/fault_tests.sh [BUILD_DIR (default build)] [--scenarios a,b] [--json FILE]
# Scenarios: camera_unplugged frames_faster stamp_past stamp_future stamp_stale_stream recognizer_restart
#            master_restart bag_5x bag_loop bag_5x_clock bag_loop_clock model_garbage slow_gestures.
# Exit status 1 when any fault left the robot unsafe.
set -eo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
if [[ ${1:-} == -h || ${1:-} == --help ]]; then exec /usr/bin/python3 "$root/scripts/fault_tests.py" --help; fi
build=$root/build
if [[ $# -gt 0 && $1 != --* ]]; then build=$1; shift; fi
[[ -f $build/devel/setup.bash ]] || { echo "fault_tests: $build/devel/setup.bash missing: build first" >&2; exit 2; }
# shellcheck disable=SC1091
source "$build/devel/setup.bash"
exec nice -n 10 /usr/bin/python3 "$root/scripts/fault_tests.py" "$@"
