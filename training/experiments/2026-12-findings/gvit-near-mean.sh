#!/usr/bin/env bash
# As gvit-near with the token-mean head (--pool mean, the paper's global-average-pooling head) instead
# of the class token: does the head explain GViT's long plateau?
set -euo pipefail
cd /work/main
nice -n 10 /usr/bin/python3 training/train_gvit.py --data /work/data/near --cache /work/data/near/cache \
  --out /work/runs/gvit-near-mean --model gvit --pool mean --epochs 8 --lr 0.001 --warmup-steps 300 --dropout 0.1 \
  --weight-decay 0.05 --workers 0 --threads 1 --no-progress "$@"
