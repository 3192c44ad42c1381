#!/usr/bin/env bash
# Is the renderer's hand shape learnable at all from clean, large views? As cnn-near4-160 (4 hand-shape
# gestures, 2-10 m, 160 px input) on the zoomed-lens renders (256 px, no sensor effects; hand ~25 px).
set -euo pipefail
cd /work/main
nice -n 10 /usr/bin/python3 training/train_gvit.py --data /work/data/hrnear4 --cache /work/data/hrnear4/cache \
  --out /work/runs/cnn-hrnear4-160 --model cnn --image-size 160 --epochs 12 --lr 0.002 --warmup-steps 100 \
  --workers 0 --threads 1 --no-progress "$@"
