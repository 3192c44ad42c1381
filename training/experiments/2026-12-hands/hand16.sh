#!/bin/bash
# Hand stage run 16 (session 6): hand-diag3's hand-only recipe (labelled centres, no jitter, no flips,
# locator features dropped, 1 epoch of the 50k) with a tighter hand crop: side 0.28 x the box height
# instead of 0.45, so the hand is ~1.6x larger in the 64-px crop. Near users' hands are sharp in the
# frame but only ~10 px in a 0.45 crop (session 6 look at val crops); session 3's 0.28-vs-0.45 result
# (47.1 vs 76.8% near) changed jitter and flips at the same time, so the side alone was never tested.
# Scored by handonly_diag.py at labelled and hand10-located centres, against hand-diag3.
set -e
cd /work/main
D=/work/data/synth C=/work/data/cache/snap1 R=/work/runs/hand16
nice -n 19 /usr/bin/python3 training/train_hand.py --stage classifier --data $D --cache $C --out $R/hand \
  --locator /work/runs/hand10/locator/best.pt --epochs 1 --no-progress --workers 0 --threads 1 \
  --true-centre-fraction 1.0 --feature-drop 1.0 --aux-weight 1.0 --hand-side 0.28 --centre-jitter 0 --no-hand-flip \
  --centre-window 2
nice -n 19 /usr/bin/python3 training/experiments/2026-12-hands/handonly_diag.py /work/runs/hand10/locator/best.pt \
  $R/hand/best.pt $D $C 2 > $R/handonly_diag.txt
