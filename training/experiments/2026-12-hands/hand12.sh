#!/bin/bash
# Hand stage run 12 (session 5): hand-diag3's hand-only net (hand shapes learned at labelled centres:
# 59.6% alone there, 46.1% at window-mean located centres) adapted to the located centres: half the
# crops at hand8's window-mean located centres (--centre-window 2), half at the labelled ones, light
# jitter, locator features still dropped (hand-only), 1 epoch at lr 0.001. Its hand-only head is then
# fused with the locator's person guess (poe_diag.py / fuse_hand.py).
set -e
cd /work/main
D=/work/data/synth C=/work/data/cache/snap1 R=/work/runs/hand12
nice -n 19 /usr/bin/python3 training/train_hand.py --stage classifier --data $D --cache $C --out $R/hand \
  --locator /work/runs/hand8/locator/best.pt --init-from /work/runs/hand-diag3/classifier/best.pt --epochs 1 \
  --lr 0.001 --warmup-steps 50 --no-progress --workers 0 --threads 1 --true-centre-fraction 0.5 --feature-drop 1.0 \
  --aux-weight 1.0 --hand-side 0.45 --centre-jitter 0.03 --no-hand-flip --centre-window 2
