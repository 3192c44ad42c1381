#!/usr/bin/env bash
# Render the embedded demo clip used by `make demo` (scripts/demo.sh):
#   test/fixtures/demo/frames/frame_NNNNN.jpg (640x480) + test/fixtures/demo/labels.jsonl (keyed by "frame").
# A person at 4-24 m performs every gesture (right arm at 4/12/20 m, left at 8/16/24 m) with pauses
# between them. Deterministic: rerunning gives the same frames. Takes about a minute on 2 cores.
#   scripts/make_demo_clip.sh [extra make_clip.py args, e.g. --seed 7]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
# The training code is one package run as modules (python3 -m training.NAME) from the repository.
export PYTHONPATH="$root${PYTHONPATH:+:$PYTHONPATH}"
exec nice -n 10 /usr/bin/python3 -m training.synth.make_clip --out "$root/test/fixtures/demo" "$@"
