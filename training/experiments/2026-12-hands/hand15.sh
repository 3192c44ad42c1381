#!/bin/bash
# Hand stage run 15 (session 6): hand12's hand-only net (50.8% alone at hand10's window-mean located
# centres after one epoch) trained 3 more epochs in one cosine schedule on the shipped locator's
# (hand10's) located centres, half labelled, light jitter, locator features dropped. Question: does
# the hand net keep rising with more epochs at located centres, and does it then add to the locator's
# person-crop guess in the late fusion (fuse_hand.py), where hand12 was given weight 0?
# Resumable: rerun this script; it continues from last.pt.
set -e
cd /work/main
D=/work/data/synth C=/work/data/cache/snap1 R=/work/runs/hand15
START=(--init-from /work/runs/hand12/hand/best.pt); [[ -f $R/hand/last.pt ]] && START=(--resume $R/hand/last.pt)
nice -n 19 /usr/bin/python3 training/train_hand.py --stage classifier --data $D --cache $C --out $R/hand \
  --locator /work/runs/hand10/locator/best.pt "${START[@]}" --epochs 3 \
  --lr 0.001 --warmup-steps 50 --no-progress --workers 0 --threads 1 --true-centre-fraction 0.5 --feature-drop 1.0 \
  --aux-weight 1.0 --hand-side 0.45 --centre-jitter 0.03 --no-hand-flip --centre-window 2
nice -n 19 /usr/bin/python3 training/fuse_hand.py --hand $R/hand/best.pt --locator /work/runs/hand10/locator/best.pt \
  --data $D --cache $C --out $R/fused
