#!/usr/bin/env bash
# GViT (default architecture, 96 px) on near users (2-10 m), no SR, with less regularisation than the
# paper: dropout 0.1 (paper 0.4), weight decay 0.05 (paper 0.0787), lr 0.001 (paper 0.00485 stayed at
# chance), 300 warm-up steps; 8 epochs = 1008 steps, the same as cnn-near.
set -euo pipefail
cd /work/main
nice -n 10 /usr/bin/python3 training/train_gvit.py --data /work/data/near --cache /work/data/near/cache \
  --out /work/runs/gvit-near --model gvit --epochs 8 --lr 0.001 --warmup-steps 300 --dropout 0.1 \
  --weight-decay 0.05 --workers 0 --threads 1 --no-progress "$@"
