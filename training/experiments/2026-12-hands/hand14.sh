#!/bin/bash
# Hand stage run 14 (session 5 -> 6): a wider locator from scratch (stem 48,96; deep 160,256; ~2x the
# default's compute), one cosine schedule over 16 epochs on the 50,000 train records, to test whether
# the default locator's plateau at ~73.5% val guess is its capacity (train and val losses are close).
# Resumable: rerun this script; it continues from last.pt.
set -e
cd /work/main
D=/work/data/synth C=/work/data/cache/snap1 R=/work/runs/hand14
RESUME=(); [[ -f $R/locator/last.pt ]] && RESUME=(--resume $R/locator/last.pt)
nice -n 10 /usr/bin/python3 training/train_hand.py --stage locator --data $D --cache $C --out $R/locator \
  --stem-channels 48,96 --deep-channels 160,256 --epochs 16 --lr 0.002 --warmup-steps 200 --no-progress \
  --workers 0 --threads 1 "${RESUME[@]}"
