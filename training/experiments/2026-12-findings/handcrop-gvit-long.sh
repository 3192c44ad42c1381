#!/usr/bin/env bash
# handcrop-gvit for 40 epochs (3320 steps): does GViT learn the localised hand shape given more steps?
set -euo pipefail
cd /work/main
nice -n 10 /usr/bin/python3 training/train_gvit.py --data /work/data/hand4 --cache /work/data/hand4/cache \
  --out /work/runs/handcrop-gvit-long --model gvit --image-size 64 --patch 8 --epochs 40 --lr 0.001 --warmup-steps 300 \
  --dropout 0.1 --weight-decay 0.05 --workers 0 --threads 1 --no-progress "$@"
