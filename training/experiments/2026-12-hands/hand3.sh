#!/bin/bash
# Hand stage run 3 (session 3): hand1's locator; classifier with a looser hand crop (0.45 x box height),
# half the centre jitter, no flips: the near-hand diagnostic gave 76.8% hand-only at labelled centres
# with 0.45 / no jitter / no flip against 47.1% with 0.28 / jitter 0.12 / flips (/work/runs/hand-diag{,2}).
set -e
cd /work/main
D=/work/data/snap1 C=/work/data/cache/snap1 R=/work/runs/hand3
nice -n 5 /usr/bin/python3 training/train_hand.py --stage classifier --data $D --cache $C --out $R/classifier --locator /work/runs/hand1/locator/best.pt --epochs 3 --no-progress --workers 1 --aux-weight 0.5 --feature-drop 0.3 --hand-side 0.45 --centre-jitter 0.06 --no-hand-flip
nice -n 5 /usr/bin/python3 training/evaluate.py --data $D --split val --cache $C --hand-locator /work/runs/hand1/locator/best.pt --hand-classifier $R/classifier/best.pt --out-json $R/eval_val.json --out-md $R/eval_val.md
nice -n 5 /usr/bin/python3 training/evaluate.py --data $D --split test --cache $C --hand-locator /work/runs/hand1/locator/best.pt --hand-classifier $R/classifier/best.pt --out-json $R/eval_test.json --out-md $R/eval_test.md
