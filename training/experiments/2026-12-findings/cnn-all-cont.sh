#!/usr/bin/env bash
# Does the CNN keep learning with more steps? cnn-all (7 epochs, cosine to 0) continued to 14 epochs:
# the schedule is recomputed for 14 epochs, so the lr restarts at the cosine value of step 2940/5880
# (0.001) and decays to 0 again (a warm restart).
set -euo pipefail
cd /work/main
nice -n 10 /usr/bin/python3 training/train_gvit.py --data /work/data/work --cache /work/data/work/cache \
  --out /work/runs/cnn-all-cont --model cnn --epochs 14 --lr 0.002 --warmup-steps 100 --workers 0 --threads 1 \
  --no-progress --resume /work/runs/cnn-all-cont/start.pt "$@"
