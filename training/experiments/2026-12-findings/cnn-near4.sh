#!/usr/bin/env bash
# Is hand shape learnable at 96 px? The small CNN on the four hand-shape gestures only (thumbs_up,
# thumbs_down, stop, beckoning), near users (2-10 m): 1329 train / 420 val records; chance = 25%.
set -euo pipefail
cd /work/main
nice -n 10 /usr/bin/python3 training/train_gvit.py --data /work/data/near4 --cache /work/data/near4/cache \
  --out /work/runs/cnn-near4 --model cnn --epochs 20 --lr 0.002 --warmup-steps 100 --workers 0 --threads 1 --no-progress "$@"
