#!/bin/bash
# Hand stage run 20 (started in session 8): a long warm restart of hand14's locator. hand19's 3 epochs
# at a quarter of the peak rate added 0.1 point of val guess; this gives the same net a second full
# cosine cycle (12 epochs, peak lr 0.001 = half of hand14's) from its last epoch, ~2.5 h alone.
# Session 9 resumed it with 2 threads (epochs 0-1 ran on 1 thread beside other work, ~17 min each).
# Resumable: rerun; train_hand.py resumes from last.pt. Then: fuse with hand18's net under the mirror
# read (mirror.sh with HAND=/work/runs/hand18/located/best.pt L=/work/runs/hand20/locator/best.pt).
set -e
cd /work/main
D=/work/data/synth C=/work/data/cache/snap1 R=/work/runs/hand20
RESUME=(); [[ -f $R/locator/last.pt ]] && RESUME=(--resume $R/locator/last.pt)
/usr/bin/python3 training/train_hand.py --stage locator --data $D --cache $C --out $R/locator \
  --stem-channels 48,96 --deep-channels 160,256 --init-from /work/runs/hand14/locator/last.pt \
  --epochs 12 --lr 0.001 --warmup-steps 200 --no-progress --workers 0 --threads 2 "${RESUME[@]}"
