#!/usr/bin/env bash
# Speed-check run of helper train-speed: HQ-Net then GViT (HQ-Net front through an SR memo) on the
# train records that existed at 20:08 (/work/data/cache/snap, images symlinked from /work/data/synth).
# GViT at --lr 0.001: the paper's 0.00485 stayed at chance for 4 epochs (gvit-lr0.00485/).
# Resumable: rerun this script; each stage resumes from last.pt. NOT exported to models/.
set -euo pipefail
PY=/usr/bin/python3
T=/work/main/training
D=/work/data/cache/snap
C=/work/data/cache/snap/cache
R=/work/runs/train-speed
resume() { [[ -f "$1/last.pt" ]] && echo "--resume $1/last.pt" || true; }
echo "=== $(date -u +%H:%M:%S) crop caches"
nice -n 10 $PY $T/cache_crops.py --data $D --cache $C --split train val
echo "=== $(date -u +%H:%M:%S) HQ-Net"
nice -n 10 $PY $T/train_hqnet.py --data $D --out $R/hqnet --epochs 3 --cache $C --workers 1 --no-progress $(resume $R/hqnet)
echo "=== $(date -u +%H:%M:%S) GViT"
nice -n 10 $PY $T/train_gvit.py --data $D --out $R/gvit --epochs 15 --cache $C --workers 0 --no-progress \
  --sr-model hqnet --hqnet-checkpoint $R/hqnet/best.pt --sr-memo-draws 3 --lr "${GVIT_LR:-0.001}" $(resume $R/gvit)
echo "=== $(date -u +%H:%M:%S) done"
