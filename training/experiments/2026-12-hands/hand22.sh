#!/bin/bash
# Hand stage run 22 (session 9): hand18's recipe on hand20's locator: a hand-only net from scratch, as
# make_default_models.sh does: first 1 epoch at the labelled hand centres (hand-diag3's recipe), then
# 4 epochs on half located, half labelled centres, then fused with hand20 under the mirror read.
# 2 threads. Resumable: rerun; each step resumes. Then evaluate: mirror.sh with R=/work/runs/hand22
# L=/work/runs/hand20/locator/best.pt HAND=/work/runs/hand22/located/best.pt (its fuse step is done).
set -e
cd /work/main
D=/work/data/synth C=/work/data/cache/snap1 R=/work/runs/hand22 L=/work/runs/hand20/locator/best.pt
resume() { if [[ -f $1/last.pt ]]; then echo "--resume $1/last.pt"; fi; }
H=(--stage classifier --data "$D" --cache "$C" --locator "$L" --workers 0 --threads 2 --fusion concat --aux-weight 1.0
   --feature-drop 1.0 --hand-side 0.45 --no-hand-flip --no-progress)
# shellcheck disable=SC2046
/usr/bin/python3 training/train_hand.py "${H[@]}" --out $R/labelled --epochs 1 --true-centre-fraction 1.0 \
  --centre-jitter 0 $(resume $R/labelled)
# shellcheck disable=SC2046
/usr/bin/python3 training/train_hand.py "${H[@]}" --out $R/located --epochs 4 --init-from $R/labelled/best.pt \
  --true-centre-fraction 0.5 --centre-jitter 0.03 --centre-window 2 --lr 0.001 --warmup-steps 50 $(resume $R/located)
/usr/bin/python3 training/fuse_hand.py --hand $R/located/best.pt --locator $L --data $D --cache $C --mirror-average --out $R/fused
