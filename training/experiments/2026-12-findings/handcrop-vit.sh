#!/usr/bin/env bash
# handcrop-gvit with the ViT-only baseline (linear patch embedding, same encoder): does the GC front help?
set -euo pipefail
cd /work/main
nice -n 10 /usr/bin/python3 training/train_gvit.py --data /work/data/hand4 --cache /work/data/hand4/cache \
  --out /work/runs/handcrop-vit --model vit --image-size 64 --patch 8 --epochs 12 --lr 0.001 --warmup-steps 300 \
  --dropout 0.1 --weight-decay 0.05 --workers 0 --threads 1 --no-progress "$@"
