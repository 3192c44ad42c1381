#!/usr/bin/env bash
# Learnability check: the small CNN baseline on near users only (2-10 m), no SR, 8 epochs.
set -euo pipefail
cd /work/main
nice -n 10 /usr/bin/python3 training/train_gvit.py --data /work/data/near --cache /work/data/near/cache \
  --out /work/runs/cnn-near --model cnn --epochs 8 --lr 0.002 --warmup-steps 100 --workers 0 --threads 1 --no-progress "$@"
