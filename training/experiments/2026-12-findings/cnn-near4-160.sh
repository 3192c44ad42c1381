#!/usr/bin/env bash
# Does a larger input unlock the hand shape? As cnn-near4 (4 hand-shape gestures, 2-10 m) at 160 px input
# (hand ~12 px instead of ~7.5 px in the net input).
set -euo pipefail
cd /work/main
nice -n 10 /usr/bin/python3 training/train_gvit.py --data /work/data/near4 --cache /work/data/near4/cache \
  --out /work/runs/cnn-near4-160 --model cnn --image-size 160 --epochs 12 --lr 0.002 --warmup-steps 100 \
  --workers 0 --threads 1 --no-progress "$@"
