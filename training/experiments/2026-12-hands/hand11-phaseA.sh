#!/bin/bash
# Hand stage run 11, phase A (session 5): the sum-fusion classifier trained at the LABELLED hand
# centres, no jitter (hand-diag3's recipe, which learned hand shapes: 59.6% hand-only at labelled
# centres), 1 epoch on the 50,000 train records; phase B then adapts it to located centres.
set -e
cd /work/main
D=/work/data/synth C=/work/data/cache/snap1 R=/work/runs/hand11
nice -n 19 /usr/bin/python3 training/train_hand.py --stage classifier --data $D --cache $C --out $R/phaseA \
  --locator /work/runs/hand8/locator/best.pt --epochs 1 --no-progress --workers 0 --threads 1 --fusion sum --aux-weight 1.0 \
  --feature-drop 0 --true-centre-fraction 1.0 --hand-side 0.45 --centre-jitter 0 --no-hand-flip
