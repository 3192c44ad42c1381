#!/bin/bash
# Hand stage run 19 (session 8): hand14's locator was still rising when its 16-epoch cosine schedule
# ended (val guess 78.9 -> 79.25% over the last two epochs), so warm-restart it from its last epoch:
# 3 more epochs, a short warm-up to a quarter of hand14's peak rate, then cosine again.
# Resumable: rerun; train_hand.py resumes from last.pt.
set -e
cd /work/main
D=/work/data/synth C=/work/data/cache/snap1 R=/work/runs/hand19
RESUME=(); [[ -f $R/locator/last.pt ]] && RESUME=(--resume $R/locator/last.pt)
/usr/bin/python3 training/train_hand.py --stage locator --data $D --cache $C --out $R/locator \
  --stem-channels 48,96 --deep-channels 160,256 --init-from /work/runs/hand14/locator/last.pt \
  --epochs 3 --lr 0.0005 --warmup-steps 100 --no-progress --workers 0 --threads 1 "${RESUME[@]}"
