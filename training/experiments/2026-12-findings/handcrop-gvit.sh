#!/usr/bin/env bash
# As handcrop (4 hand-shape gestures, 2-10 m, crop around the hand, 64 px) with GViT (patch 8: 8x8 tokens)
# at the gvit-near recipe: can GViT learn the hand shape once it is localised?
set -euo pipefail
cd /work/main
nice -n 10 /usr/bin/python3 training/train_gvit.py --data /work/data/hand4 --cache /work/data/hand4/cache \
  --out /work/runs/handcrop-gvit --model gvit --image-size 64 --patch 8 --epochs 12 --lr 0.001 --warmup-steps 300 \
  --dropout 0.1 --weight-decay 0.05 --workers 0 --threads 1 --no-progress "$@"
