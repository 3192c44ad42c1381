#!/bin/bash
# HQ-Net on the whole 50,000-record train split (session 7), the ">= 50k samples" for the SR net.
# train_hqnet.py's default architecture (width 8, latents 16/32/64: the paper's 284/552/2048 scaled
# down for 2 CPU cores, training/MODEL_CHOICES.md) and the paper's optimiser settings; 4 epochs, one
# cosine schedule. Pairs: the webcam crop and the zoomed-lens crop of the same scene (`hr_image`).
# Runs on one core beside a locator run. Resumable: rerun this script; it continues from last.pt.
set -e
cd /work/main
D=/work/data/synth C=/work/data/cache/snap1 R=/work/runs/hqnet50k
echo "=== $(date -u +%H:%M:%S) crop caches"
/usr/bin/python3 training/cache_crops.py --data $D --cache $C --split train val test --workers 1
RESUME=(); [[ -f $R/hqnet/last.pt ]] && RESUME=(--resume "$R/hqnet/last.pt")
echo "=== $(date -u +%H:%M:%S) HQ-Net"
/usr/bin/python3 training/train_hqnet.py --data $D --cache $C --out $R/hqnet --epochs 4 \
  --workers 0 --threads 1 --no-progress "${RESUME[@]}"
echo "=== $(date -u +%H:%M:%S) done"
