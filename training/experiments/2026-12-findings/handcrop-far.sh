#!/usr/bin/env bash
# As handcrop for far users (10-28 m): does the 640x480 frame still carry the hand shape there?
set -euo pipefail
cd /work/main
nice -n 10 /usr/bin/python3 /work/runs/handcrop/hand_boxes.py /work/data/far4 /work/data/hand4far
nice -n 10 /usr/bin/python3 training/train_gvit.py --data /work/data/hand4far --cache /work/data/hand4far/cache \
  --out /work/runs/handcrop-far --model cnn --image-size 64 --epochs 12 --lr 0.002 --warmup-steps 100 \
  --workers 0 --threads 1 --no-progress "$@"
