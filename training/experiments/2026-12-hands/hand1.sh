#!/bin/bash
# Hand stage, first full run (session 3): snapshot of 28358 train / 2000 val records of /work/data/synth
set -e
cd /work/main
D=/work/data/snap1 C=/work/data/cache/snap1 R=/work/runs/hand1
nice -n 5 /usr/bin/python3 training/train_hand.py --stage locator --data $D --cache $C --out $R/locator --epochs 5 --no-progress --workers 1
nice -n 5 /usr/bin/python3 training/train_hand.py --stage classifier --data $D --cache $C --out $R/classifier --locator $R/locator/best.pt --epochs 8 --no-progress --workers 1
nice -n 5 /usr/bin/python3 training/evaluate.py --data $D --split val --cache $C --hand-locator $R/locator/best.pt --hand-classifier $R/classifier/best.pt --out-json $R/eval_val.json --out-md $R/eval_val.md
