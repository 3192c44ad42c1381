#!/bin/bash
# Distillation run (session 18): can one locator read like the shipped two-locator ensemble at one
# locator's cost? The student starts from hand30p (deep 256,384; the ensemble's second member) and
# trains EPOCHS more epochs on the records hand30p was trained on (synth50) with the ensemble's guess
# as a soft target beside the labels (train_hand.py --teacher models/hand_locator.onnx, T^2 KL at
# temperature TEMP, weight W); then its person-crop guess, mirror read, on val (the split that
# decides; test only once a student is chosen). Baselines on val under the mirror read: hand30p
# 80.45%, the ensemble 81.55%. Resumable (train_hand.py --resume from last.pt).
#   R=/work/runs/distill1 training/experiments/2026-12-hands/distill.sh
set -e
cd "$(dirname "$0")/../../.."
D=${D:-/work/data/synth50} V=${V:-/work/data/synth} C=${C:-/work/data/cache} R=${R:-/work/runs/distill1}
INIT=${INIT:-/work/runs/hand30p/locator/last.pt} TEACHER=${TEACHER:-models/hand_locator.onnx}
EPOCHS=${EPOCHS:-4} LR=${LR:-0.0005} WARMUP=${WARMUP:-100} W=${W:-1.0} TEMP=${TEMP:-2.0}
STEM=${STEM:-48,96} DEEP=${DEEP:-256,384} THREADS=${THREADS:-2} SEED=${SEED:-0}
PY=/usr/bin/python3
stage() { echo "=== $(date -u +%H:%M:%S) $*"; }
RESUME=(); [[ -f $R/locator/last.pt ]] && RESUME=(--resume $R/locator/last.pt)
stage "train the student (init $INIT, teacher $TEACHER, weight $W, temperature $TEMP)"
[[ -f $R/locator/done ]] || { $PY training/train_hand.py --stage locator --data $D --cache $C --out $R/locator \
  --stem-channels $STEM --deep-channels $DEEP --init-from "$INIT" --teacher "$TEACHER" --distill-weight $W \
  --distill-temperature $TEMP --epochs $EPOCHS --lr $LR --warmup-steps $WARMUP --no-progress --workers 0 \
  --threads $THREADS --seed $SEED "${RESUME[@]}" && touch $R/locator/done; }
stage "the student's guess on val (mirror read), beside hand30p's"
$PY training/experiments/2026-12-hands/ensemble_diag.py $V $C "$INIT" $R/locator/last.pt --split val --threads $THREADS
stage "done"
