#!/bin/bash
# Hand stage run 17 (session 6): the default-width locator with a larger input, 128 px instead of 96
# (heat grid 32 instead of 24), from scratch in one 16-epoch cosine schedule, beside hand14 (the wider
# net at 96 px). Where hand14 tests capacity, this tests input resolution: near users' hands are
# sharp in the frame but a few pixels in the 96-px person crop, and 2-5 m is the test split's
# second-worst bin (71.3%). ~1.8x the default's compute.
# Resumable: rerun this script; it continues from last.pt.
set -e
cd /work/main
D=/work/data/synth C=/work/data/cache/snap1 R=/work/runs/hand17
RESUME=(); [[ -f $R/locator/last.pt ]] && RESUME=(--resume $R/locator/last.pt)
nice -n 10 /usr/bin/python3 training/train_hand.py --stage locator --data $D --cache $C --out $R/locator \
  --locator-size 128 --epochs 16 --lr 0.002 --warmup-steps 200 --no-progress \
  --workers 0 --threads 1 "${RESUME[@]}"
