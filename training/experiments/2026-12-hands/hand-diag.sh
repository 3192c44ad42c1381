#!/bin/bash
# Diagnostic (session 3): can the hand branch learn hand shapes alone? Near users (< 10 m), crops at the
# labelled hand only (true-centre fraction 1), locator features always dropped (feature drop 1).
cd /work/main
nice -n 5 /usr/bin/python3 training/train_hand.py --stage classifier --data /work/data/snap1near --cache /work/data/cache/snap1near \
  --out /work/runs/hand-diag/classifier --locator /work/runs/hand1/locator/best.pt --epochs 4 --no-progress --workers 0 \
  --true-centre-fraction 1.0 --feature-drop 1.0 --aux-weight 1.0
