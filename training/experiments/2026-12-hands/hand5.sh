#!/bin/bash
# Hand stage run 5 (session 4), step 1: does continuing hand1's locator (warm start, fresh cosine
# schedule) raise the val hit rate and person-crop guess above epoch 5's? 2 epochs on snap1 (28,358).
set -e
cd /work/main
D=/work/data/snap1 C=/work/data/cache/snap1 R=/work/runs/hand5
nice -n 5 /usr/bin/python3 training/train_hand.py --stage locator --data $D --cache $C --out $R/locator \
  --init-from /work/runs/hand1/locator/best.pt --epochs 2 --lr 0.001 --warmup-steps 50 --no-progress --workers 0 --threads 1
