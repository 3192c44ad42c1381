#!/usr/bin/env bash
# The small CNN baseline on all distances (6724 train records of /work/data/synth, val 2000), no SR.
set -euo pipefail
cd /work/main
nice -n 10 /usr/bin/python3 training/train_gvit.py --data /work/data/work --cache /work/data/work/cache \
  --out /work/runs/cnn-all --model cnn --epochs 12 --lr 0.002 --warmup-steps 100 --workers 0 --threads 1 --no-progress "$@"
