#!/usr/bin/env bash
# Builds the libFuzzer targets of fuzz/ with clang (ASan + UBSan) in their own folder and runs each for
# a bounded time, then prints executions and findings per target. Not part of make test: the committed
# findings are replayed there by test/test_fuzz_regressions.cpp.
#   scripts/fuzz.sh [--time SECONDS_PER_TARGET] [--targets "sidecar behavior_yaml behavior_messages crop recognizer eval_bag"]
#                   [--build DIR] [--catkin-build DIR] [--jobs N]
# Needs clang and libclang-rt-14-dev (URGR_DEPS_FUZZ=1 scripts/install_deps.sh). --catkin-build is a
# catkin build folder of urgr (for the generated messages urgr_eval needs; default: build).
# A finding is written to BUILD/findings/TARGET/; copy it to fuzz/regressions/TARGET/ once fixed.
# Exit status: 0 when no target found anything, 1 otherwise, 2 on a build or usage error.
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=120
targets="sidecar behavior_yaml behavior_messages crop recognizer eval_bag"
build=$root/build-fuzz
catkin_build=$root/build
jobs=2
while (($#)); do
  case $1 in
    --time) seconds=$2; shift 2 ;;
    --targets) targets=$2; shift 2 ;;
    --build) build=$2; shift 2 ;;
    --catkin-build) catkin_build=$2; shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    -h|--help) sed -n 2,10p "$0"; exit 0 ;;
    *) echo "fuzz: unknown argument $1" >&2; exit 2 ;;
  esac
done
[[ $seconds =~ ^[0-9]+$ ]] || { echo "fuzz: --time must be whole seconds, got $seconds" >&2; exit 2; }
command -v clang++ >/dev/null || { echo "fuzz: clang++ missing (URGR_DEPS_FUZZ=1 scripts/install_deps.sh)" >&2; exit 2; }
catkin_build=$(cd "$catkin_build" 2>/dev/null && pwd || echo "$catkin_build")

echo "fuzz: building in $build"
nice -n 10 cmake -S "$root/fuzz" -B "$build" -DCMAKE_CXX_COMPILER=clang++ -DURGR_CATKIN_BUILD="$catkin_build" \
  -DPYTHON_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3 >"$build.configure.log" 2>&1 ||
  { cat "$build.configure.log"; exit 2; }
nice -n 10 cmake --build "$build" -j"$jobs" >"$build/build.log" 2>&1 || { tail -40 "$build/build.log"; exit 2; }

# The suite's small test models and the colour classifier (the same scripts as make test).
models=$build/test_models
eval_models=$build/test_models_eval
[[ -f $models/gvit.onnx ]] || /usr/bin/python3 "$root/test/tools/make_test_models.py" "$models" >"$build/models.log" 2>&1 ||
  { cat "$build/models.log"; exit 2; }
[[ -f $eval_models/colour_classifier.onnx ]] || /usr/bin/python3 "$root/test/tools/make_colour_classifier.py" "$eval_models" \
  >>"$build/models.log" 2>&1 || { cat "$build/models.log"; exit 2; }
export URGR_FUZZ_TEST_MODELS=$models URGR_FUZZ_EVAL_MODELS=$eval_models
# Abort on the first UBSan report; OpenCV's own error lines (a net that fails to run) would flood the logs.
export OPENCV_LOG_LEVEL=FATAL UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ASAN_OPTIONS=abort_on_error=1:detect_leaks=1

declare -A max_len=([sidecar]=4096 [behavior_yaml]=4096 [behavior_messages]=4096 [crop]=64 [recognizer]=2048 [eval_bag]=2048)
printf '%-14s %8s %12s %8s %9s %6s  %s\n' target seconds executions exec/s findings slow log > "$build/summary.txt"
status=0
for target in $targets; do
  binary=$build/fuzz_$target
  [[ -n ${max_len[$target]:-} ]] || { echo "fuzz: unknown target $target" >&2; exit 2; }
  if [[ ! -x $binary ]]; then
    echo "fuzz: $target not built (see $build/build.log)"; status=1; continue
  fi
  corpus=$build/corpus/$target
  findings=$build/findings/$target
  mkdir -p "$corpus" "$findings"
  cp -n "$root/fuzz/corpus/$target"/* "$corpus"/ 2>/dev/null
  [[ -d $root/fuzz/regressions/$target ]] && cp -n "$root/fuzz/regressions/$target"/* "$corpus"/ 2>/dev/null
  log=$build/$target.log
  # Findings: crash-, leak-, timeout-, oom- files; slow-unit- files (over 10 s) are listed apart.
  count_findings() { find "$findings" -type f ! -name 'slow-unit-*' | wc -l; }
  count_slow() { find "$findings" -type f -name 'slow-unit-*' | wc -l; }
  before=$(count_findings)
  slow_before=$(count_slow)
  echo "fuzz: $target for $seconds s (log $log)"
  start=$SECONDS
  dict=()
  [[ -f $root/fuzz/$target.dict ]] && dict=(-dict="$root/fuzz/$target.dict")
  nice -n 10 "$binary" -max_total_time="$seconds" -timeout=60 -rss_limit_mb=3072 -max_len="${max_len[$target]}" \
    "${dict[@]}" -print_final_stats=1 -artifact_prefix="$findings/" "$corpus" >"$log" 2>&1
  elapsed=$((SECONDS - start))
  executions=$(grep -oP 'stat::number_of_executed_units:\s*\K[0-9]+' "$log" | tail -1)
  [[ -n $executions ]] || executions=$(grep -oP '^#\K[0-9]+' "$log" | tail -1)
  found=$(( $(count_findings) - before ))
  slow=$(( $(count_slow) - slow_before ))
  ((found > 0)) && status=1
  printf '%-14s %8s %12s %8s %9s %6s  %s\n' "$target" "$elapsed" "${executions:-0}" \
    "$(( ${executions:-0} / (elapsed > 0 ? elapsed : 1) ))" "$found" "$slow" "$log" >> "$build/summary.txt"
  if ((found > 0)); then
    grep -m3 -E 'ERROR|runtime error|terminate called|what\(\)' "$log" | sed 's/^/    /'
    find "$findings" -type f -newer "$build/build.log" | sed 's/^/    finding: /'
  fi
done
echo
cat "$build/summary.txt"
exit $status
