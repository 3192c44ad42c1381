#!/usr/bin/env bash
# Localisation test: the same webcam frames and labels as cnn-near4 (4 hand-shape gestures, 2-10 m), but
# cropped around the gesturing hand (box recovered from the generator by hand_boxes.py; 2.2 x hand
# extent), 64 px input, small CNN, same recipe.
set -euo pipefail
cd /work/main
nice -n 10 /usr/bin/python3 /work/runs/handcrop/hand_boxes.py /work/data/near4 /work/data/hand4
nice -n 10 /usr/bin/python3 training/train_gvit.py --data /work/data/hand4 --cache /work/data/hand4/cache \
  --out /work/runs/handcrop --model cnn --image-size 64 --epochs 12 --lr 0.002 --warmup-steps 100 \
  --workers 0 --threads 1 --no-progress "$@"
