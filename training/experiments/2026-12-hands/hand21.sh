#!/bin/bash
# Hand stage run 21 (session 9): the fair HQ-Net row. hand19's recipe exactly (hand14's locator
# warm-restarted for 3 epochs, lr 0.0005, 100 warm-up steps), but every person crop passes through
# hqnet50k's HQ-Net first, as urgr_node does with models/hqnet.onnx loaded (box diagonal < 230 px,
# after augmentation). Compare with hand19 (the same steps on unrestored crops). 2 threads.
# Resumable: rerun; train_hand.py resumes from last.pt. Then fuse with hand18's net under the mirror
# read and evaluate behind the same front (mirror.sh with L=hand21, SR=hqnet).
set -e
cd /work/main
D=/work/data/synth C=/work/data/cache/snap1 R=/work/runs/hand21
RESUME=(); [[ -f $R/locator/last.pt ]] && RESUME=(--resume $R/locator/last.pt)
/usr/bin/python3 training/train_hand.py --stage locator --data $D --cache $C --out $R/locator \
  --stem-channels 48,96 --deep-channels 160,256 --init-from /work/runs/hand14/locator/last.pt \
  --sr-model hqnet --hqnet-checkpoint /work/runs/hqnet50k/hqnet/best.pt \
  --epochs 3 --lr 0.0005 --warmup-steps 100 --no-progress --workers 0 --threads 2 "${RESUME[@]}"
