#!/usr/bin/env bash
# Builds urgr with -DURGR_SANITIZE=ON (AddressSanitizer + UndefinedBehaviorSanitizer, gcc) in its own
# folder and runs every gtest and rostest through ctest under it. Each sanitized process writes its
# reports to BUILD/sanitizer/; any report fails the run, also one from a node that a test does not
# watch. The Python nodes and test scripts are not instrumented (nothing to sanitize in them).
#   scripts/sanitize.sh [BUILD_DIR (default build-asan)] [ctest -R REGEX]
# Exit status: 0 when the tests pass and no sanitizer reported anything.
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build-asan}
filter=${2:-}
cd "$root"

nice -n 10 cmake -S . -B "$build" -DURGR_SANITIZE=ON -DPYTHON_EXECUTABLE=/usr/bin/python3 \
  -DPython3_EXECUTABLE=/usr/bin/python3 >"$build.configure.log" 2>&1 || { cat "$build.configure.log"; exit 2; }
echo "sanitize: building in $build"
nice -n 10 cmake --build "$build" -j2 >"$build/build.log" 2>&1 || { tail -40 "$build/build.log"; exit 2; }
nice -n 10 cmake --build "$build" --target tests -j2 >>"$build/build.log" 2>&1 || { tail -40 "$build/build.log"; exit 2; }

reports=$build/sanitizer
rm -rf "$reports" "$build/test_results"
mkdir -p "$reports"
export ROS_HOME=$(mktemp -d /tmp/urgr-asan-ros.XXXXXX)
trap 'rm -rf "$ROS_HOME"' EXIT
# Leaks are not checked: roscpp and OpenCV keep process-lifetime singletons that LSan would list.
# verify_asan_link_order=0: the nodelet manager is not instrumented but loads urgr's instrumented nodelets.
export ASAN_OPTIONS="detect_leaks=0:verify_asan_link_order=0:log_path=$reports/asan:abort_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:log_path=$reports/ubsan"
echo "sanitize: ctest ${filter:+-R $filter} (sanitizer reports in $reports)"
(cd "$build" && nice -n 10 ctest --output-on-failure ${filter:+-R "$filter"}) | tee "$build/ctest.log"
ctest_status=${PIPESTATUS[0]}

status=0
echo
echo "sanitize: $(grep -E 'tests passed|tests failed' "$build/ctest.log" | tail -1)"
((ctest_status == 0)) || { echo "sanitize: ctest FAILED"; status=1; }
shopt -s nullglob
found=("$reports"/*)
if ((${#found[@]})); then
  echo "sanitize: ${#found[@]} sanitizer report(s):"
  for report in "${found[@]}"; do
    echo "--- $report"
    grep -m4 -E 'ERROR|runtime error|SUMMARY' "$report"
  done
  status=1
else
  echo "sanitize: no AddressSanitizer or UndefinedBehaviorSanitizer report from any process"
fi
exit $status
