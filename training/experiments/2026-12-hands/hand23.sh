#!/bin/bash
# Hand stage run 23 (session 10): does fresh data move the shipped locator? The data of sessions 1-9
# is gone with their machines, and the shipped models are all that is left of their training. So:
# the shipped locator, read back from models/hand_locator.onnx (onnx_import; its BatchNorms take the
# statistics of these crops), fine-tuned on 12,000 train records it never saw (seed 1001, the same
# generator) for EPOCHS epochs (cosine from LR); then the shipped classifier's hand-only head
# re-weighted on val for the new locator (fuse_hand.py --hand models/hand_classifier.onnx: its hand
# head already carries w = 0.25, so --weights 0-4 spans w = 0-1), and val/test under the mirror read.
# The baseline is the shipped pair on the same val/test (80.70% / 76.4%). 2 threads. Resumable.
#   generate first: training/synth/generate.py --out $D --split train --seed 1001 --count 12000 --workers 2
# hand24 is the same with clutter in the train split's procedural scenes (D=/work/data/clutter
# R=/work/runs/hand24: --seed 1002 --count 12000 --clutter-fraction 0.7, then link_split.py --src
# /work/data/synth --dst /work/data/clutter --split val).
# Session 11's hand25 / hand26 are hand23 / hand24 with SEED=1 (weights' sample order and
# augmentation), THREADS=1 each side by side: more ingredients for soup_locator.py.
# hand28 (prepared in session 11, run in session 12: test 76.4%, as shipped; training/README.md) settles whether clutter helps: the
# shipped locator's recipe from scratch (hand14: 16 epochs, cosine from lr 0.002, 200 warm-up steps) on
# 50,000 clutter records (seed 1002, --clutter-fraction 0.7; session 11 generated them), INIT empty:
#   INIT= EPOCHS=16 LR=0.002 WARMUP=200 D=/work/data/clutter R=/work/runs/hand28 hand23.sh
#   (estimated ~7 min an epoch on 2 quiet threads: 1563 steps at the ~0.26 s of session 10)
# hand30 (session 13): hand28 with the deep stages 1.5x wider (DEEP=256,384: 2.1x the parameters,
# ~1.25x the step time; hand28 guesses only 85% of its own train records right, fit_diag.py):
#   INIT= EPOCHS=16 LR=0.002 WARMUP=200 DEEP=256,384 D=/work/data/clutter R=/work/runs/hand30
set -e
cd /work/main
D=${D:-/work/data/synth} C=${C:-/work/data/cache} R=${R:-/work/runs/hand23}
EPOCHS=${EPOCHS:-4} LR=${LR:-0.0005} SEED=${SEED:-0} THREADS=${THREADS:-2} WARMUP=${WARMUP:-100}
STEM=${STEM:-48,96} DEEP=${DEEP:-160,256}  # the shipped locator's widths
INIT=${INIT-models/hand_locator.onnx}  # empty: from scratch
INIT_ARGS=(); [[ -n $INIT ]] && INIT_ARGS=(--init-from "$INIT")
PY=/usr/bin/python3
stage() { echo "=== $(date -u +%H:%M:%S) $*"; }
RESUME=(); [[ -f $R/locator/last.pt ]] && RESUME=(--resume $R/locator/last.pt)
stage "train the locator (init: ${INIT:-none})"
[[ -f $R/locator/done ]] || { $PY training/train_hand.py --stage locator --data $D --cache $C --out $R/locator \
  --stem-channels $STEM --deep-channels $DEEP "${INIT_ARGS[@]}" \
  --epochs $EPOCHS --lr $LR --warmup-steps $WARMUP --no-progress --workers 0 --threads $THREADS --seed $SEED "${RESUME[@]}" \
  && touch $R/locator/done; }
for L in best last; do
  stage "fuse the shipped hand head with the $L locator, mirror average"
  [[ -f $R/fused_$L/best.pt ]] || $PY training/fuse_hand.py --hand models/hand_classifier.onnx \
    --locator $R/locator/$L.pt --data $D --cache $C --mirror-average --weights 0,1,2,3,4 --out $R/fused_$L
done
# The pair whose fusion scored higher on val goes on to val and test (of EVAL_DATA: the synth folder
# with the held-out splits).
EVAL_DATA=${EVAL_DATA:-/work/data/synth}
pick=$($PY -c "import sys, torch; v = {l: torch.load(f'$R/fused_{l}/best.pt', map_location='cpu')['val']['metric'] for l in ('best', 'last')}; print(max(v, key=v.get)); print(v, file=sys.stderr)")
for split in val test; do
  stage "evaluate the $pick pair on $split"
  [[ -f $R/eval_$split.json ]] || $PY training/evaluate.py --data $EVAL_DATA --split $split --cache $C \
    --hand-locator $R/locator/$pick.pt --hand-classifier $R/fused_$pick/best.pt \
    --out-json $R/eval_$split.json --out-md $R/eval_$split.md > /dev/null
done
stage "done"
