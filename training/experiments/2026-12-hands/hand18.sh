#!/bin/bash
# Hand stage run 18 (session 7): a hand-only net from scratch on the shipped locator (hand14), as
# make_default_models.sh does: first 1 epoch at the labelled hand centres (hand-diag3's recipe), then
# 4 epochs on half located, half labelled centres, then fused with hand14 (w chosen on val).
# (hand15's net cannot be warm-started here: its concat head was built for hand10's 128 features and
# train_hand.py --init-from refuses another architecture.) Resumable: rerun; each step resumes.
set -e
cd /work/main
D=/work/data/synth C=/work/data/cache/snap1 R=/work/runs/hand18 L=/work/runs/hand14/locator/best.pt
resume() { if [[ -f $1/last.pt ]]; then echo "--resume $1/last.pt"; fi; }
H=(--stage classifier --data "$D" --cache "$C" --locator "$L" --workers 0 --threads 1 --fusion concat --aux-weight 1.0
   --feature-drop 1.0 --hand-side 0.45 --no-hand-flip --no-progress)
# shellcheck disable=SC2046
/usr/bin/python3 training/train_hand.py "${H[@]}" --out $R/labelled --epochs 1 --true-centre-fraction 1.0 \
  --centre-jitter 0 $(resume $R/labelled)
# shellcheck disable=SC2046
/usr/bin/python3 training/train_hand.py "${H[@]}" --out $R/located --epochs 4 --init-from $R/labelled/best.pt \
  --true-centre-fraction 0.5 --centre-jitter 0.03 --centre-window 2 --lr 0.001 --warmup-steps 50 $(resume $R/located)
/usr/bin/python3 training/fuse_hand.py --hand $R/located/best.pt --locator $L --data $D --cache $C --out $R/fused
