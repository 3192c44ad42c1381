#!/usr/bin/env bash
# Learnability, longer: the small CNN on near users only (2-10 m), 40 epochs (~5000 steps), no SR.
set -euo pipefail
cd /work/main
nice -n 10 /usr/bin/python3 training/train_gvit.py --data /work/data/near --cache /work/data/near/cache \
  --out /work/runs/cnn-near-long --model cnn --epochs 40 --lr 0.002 --warmup-steps 100 --workers 0 --threads 1 --no-progress "$@"
