#!/bin/bash
# Hand stage run 4 (session 4): sum fusion (hand head + person head initialised as the locator's
# guess, each with its own loss), hand crop 0.45, jitter 0.06, no flips; hand1's locator; snap1.
set -e
cd /work/main
D=/work/data/snap1 C=/work/data/cache/snap1 R=/work/runs/hand4 L=/work/runs/hand1/locator/best.pt
nice -n 5 /usr/bin/python3 training/train_hand.py --stage classifier --data $D --cache $C --out $R/classifier --locator $L \
  --epochs 4 --no-progress --workers 0 --threads 1 --fusion sum --aux-weight 1.0 --feature-drop 0.2 \
  --hand-side 0.45 --centre-jitter 0.06 --no-hand-flip
nice -n 5 /usr/bin/python3 training/evaluate.py --data $D --split val --cache $C --hand-locator $L --hand-classifier $R/classifier/best.pt --out-json $R/eval_val.json --out-md $R/eval_val.md
