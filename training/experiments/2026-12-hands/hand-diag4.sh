#!/bin/bash
# Diagnostic 4 (session 4): hand-diag3 with the labelled centre jittered like the locator error (sigma 0.1 of the side):
# flips, locator features dropped) on ALL distances of the 50k train split, 1 epoch: does the hand
# branch learn hand shapes when it sees far users too? Scored per distance bin by handonly_diag.py.
cd /work/main
nice -n 15 /usr/bin/python3 training/train_hand.py --stage classifier --data /work/data/synth --cache /work/data/cache/snap1 \
  --out /work/runs/hand-diag4/classifier --locator /work/runs/hand8/locator/best.pt --epochs 1 --no-progress --workers 0 \
  --threads 1 --true-centre-fraction 1.0 --feature-drop 1.0 --aux-weight 1.0 --hand-side 0.45 --centre-jitter 0.1 --no-hand-flip
