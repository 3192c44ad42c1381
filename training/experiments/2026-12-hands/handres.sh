#!/bin/bash
# Diagnosis (session 12): is the hand-only net's weakness on clear near hands the hand's size in its
# input? handclean (session 11: 64-px input, crop side 0.45 x box height, loss 0.75/head after 8
# epochs) against: the same at 128 px (E1), and 64 px with a crop side of 0.25 (E2, the hand ~2x larger).
set -e; cd /work/main
# /work/data/nearclean (session 11; the 4,225 train records < 10 m with no edge case of /work/data/mix, all val):
#   mkdir -p N && : > N/labels.jsonl && cp /work/data/mix/generator.json N/
#   link_split.py --src /work/data/mix --dst N --split train --max-distance 10 --no-edge-cases
#   link_split.py --src /work/data/mix --dst N --split val
# handclean (session 11, the baseline): this run's flags with --hand-side 0.45 at the default 64 px.
# Results: training/README.md, session 12; read with handonly_diag.py (the hand-only column).
run() {  # NAME extra flags...
  local name=$1; shift
  [[ -f /work/runs/handres/$name/done ]] && return
  /usr/bin/python3 training/train_hand.py --stage classifier --data /work/data/nearclean --cache /work/data/cache \
    --locator models/hand_locator.onnx --out /work/runs/handres/$name --workers 0 --threads 1 --fusion concat \
    --aux-weight 1.0 --feature-drop 1.0 --no-hand-flip --true-centre-fraction 1.0 --centre-jitter 0 \
    --epochs 8 --lr 0.002 --warmup-steps 50 --no-progress "$@" && touch /work/runs/handres/$name/done
}
run side025 --hand-side 0.25
run px128 --hand-side 0.45 --hand-size 128
# Session 13: the trunk's cells pooled by a learnt softmax weight instead of their mean (--hand-pool
# attention), so the hand's cells can outweigh the background around it; at the shipped framing.
run attn045 --hand-side 0.45 --hand-pool attention ${THREADS:+--threads $THREADS}
