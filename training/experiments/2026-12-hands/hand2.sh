#!/bin/bash
# Hand stage run 2 (session 3): hand1's locator; classifier with the hand-only auxiliary head (0.5) and
# locator-feature drop 0.3 (hand1's classifier leaned on the locator features: 66.1% = the locator's guess)
set -e
cd /work/main
D=/work/data/snap1 C=/work/data/cache/snap1 R=/work/runs/hand2
nice -n 5 /usr/bin/python3 training/train_hand.py --stage classifier --data $D --cache $C --out $R/classifier --locator /work/runs/hand1/locator/best.pt --epochs 8 --no-progress --workers 1 --aux-weight 0.5 --feature-drop 0.3
nice -n 5 /usr/bin/python3 training/evaluate.py --data $D --split val --cache $C --hand-locator /work/runs/hand1/locator/best.pt --hand-classifier $R/classifier/best.pt --out-json $R/eval_val.json --out-md $R/eval_val.md
