#!/bin/bash
# Hand stage run 13 (session 5): hand10's locator continued 3 more epochs on the 50,000 train records
# (lr 0.0005, warm-up 100 steps), then fused with hand12's hand-only net (weight chosen on val), val and test.
set -e
cd /work/main
D=/work/data/synth C=/work/data/cache/snap1 R=/work/runs/hand13
nice -n 10 /usr/bin/python3 training/train_hand.py --stage locator --data $D --cache $C --out $R/locator \
  --init-from /work/runs/hand10/locator/best.pt --epochs 3 --lr 0.0005 --warmup-steps 100 --no-progress --workers 0 --threads 1
nice -n 10 /usr/bin/python3 training/fuse_hand.py --hand /work/runs/hand12/hand/best.pt --locator $R/locator/best.pt \
  --data $D --cache $C --out $R/fused
for split in val test; do
  nice -n 10 /usr/bin/python3 training/evaluate.py --data $D --split $split --cache $C --hand-locator $R/locator/best.pt \
    --hand-classifier $R/fused/best.pt --out-json $R/eval_$split.json --out-md $R/eval_$split.md
done
