#!/bin/bash
# Hand stage run 7 (session 4): classifier on hand6's locator (snap2, 43,949 train records):
# sum fusion (person head = the locator's guess at the start), crops only at the located centres
# (as at run time), hand side 0.45, jitter 0.06, no flips, hand-only loss weight 1, no feature drop.
set -e
cd /work/main
D=/work/data/snap2 C=/work/data/cache/snap1 R=/work/runs/hand7 L=/work/runs/hand6/locator/best.pt
nice -n 5 /usr/bin/python3 training/train_hand.py --stage classifier --data $D --cache $C --out $R/classifier --locator $L \
  --epochs 2 --no-progress --workers 0 --threads 1 --fusion sum --aux-weight 1.0 --feature-drop 0 \
  --true-centre-fraction 0 --hand-side 0.45 --centre-jitter 0.06 --no-hand-flip
