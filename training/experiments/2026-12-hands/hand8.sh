#!/bin/bash
# Hand stage run 8 (session 4): the full 50,000-record train split (generation finished): hand6's
# locator continued 2 epochs, then the classifier of hand7's recipe on it, then val and test.
set -e
cd /work/main
D=/work/data/synth C=/work/data/cache/snap1 R=/work/runs/hand8
nice -n 5 /usr/bin/python3 training/train_hand.py --stage locator --data $D --cache $C --out $R/locator \
  --init-from /work/runs/hand6/locator/best.pt --epochs 2 --lr 0.001 --warmup-steps 50 --no-progress --workers 0 --threads 1
nice -n 5 /usr/bin/python3 training/train_hand.py --stage classifier --data $D --cache $C --out $R/classifier \
  --locator $R/locator/best.pt --epochs 2 --no-progress --workers 0 --threads 1 --fusion sum --aux-weight 1.0 \
  --feature-drop 0 --true-centre-fraction 0 --hand-side 0.45 --centre-jitter 0.06 --no-hand-flip
for split in val test; do
  nice -n 5 /usr/bin/python3 training/evaluate.py --data $D --split $split --cache $C --hand-locator $R/locator/best.pt \
    --hand-classifier $R/classifier/best.pt --out-json $R/eval_$split.json --out-md $R/eval_$split.md
done
