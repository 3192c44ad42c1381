#!/bin/bash
# Diagnostic 2 (session 3): as hand-diag (hand-only, labelled centres, near users) but a looser crop
# (side 0.45 x box height, ~ last session's 3.2 x hand extent), no centre jitter, no flip.
cd /work/main
nice -n 5 /usr/bin/python3 training/train_hand.py --stage classifier --data /work/data/snap1near --cache /work/data/cache/snap1near \
  --out /work/runs/hand-diag2/classifier --locator /work/runs/hand1/locator/best.pt --epochs 4 --no-progress --workers 0 \
  --true-centre-fraction 1.0 --feature-drop 1.0 --aux-weight 1.0 --hand-side 0.45 --centre-jitter 0 --no-hand-flip
