#!/usr/bin/env bash
# Upper bound on what the renders carry: the small CNN on the zoomed-lens (hr, 256 px) images as frames,
# person box mapped into them, all distances; same recipe as cnn-all. NOT a deployable model.
set -euo pipefail
cd /work/main
nice -n 10 /usr/bin/python3 training/train_gvit.py --data /work/data/hrframe --cache /work/data/hrframe/cache \
  --out /work/runs/cnn-hr --model cnn --epochs 12 --lr 0.002 --warmup-steps 100 --workers 0 --threads 1 --no-progress "$@"
