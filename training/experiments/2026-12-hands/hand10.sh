#!/bin/bash
# Hand stage run 10 (session 5): hand8's locator continued 3 more epochs on the 50,000 train records
# (lr 0.0007, warm-up 100 steps), at nice 19 so that benchmarks beside it get the cores first.
set -e
cd /work/main
D=/work/data/synth C=/work/data/cache/snap1 R=/work/runs/hand10
nice -n 19 /usr/bin/python3 training/train_hand.py --stage locator --data $D --cache $C --out $R/locator \
  --init-from /work/runs/hand8/locator/best.pt --epochs 3 --lr 0.0007 --warmup-steps 100 --no-progress --workers 0 --threads 1
