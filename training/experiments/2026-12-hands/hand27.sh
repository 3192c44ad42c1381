#!/bin/bash
# Hand stage run 27 (session 11): the shipped hand classifier itself fine-tuned, not re-weighted. Its
# hand-only net reads the hand shape (thumbs up / down, stop, beckoning) on only 4 of 5 val crops even at
# 2-15 m and the labelled hand centre (training/README.md, session 11), and its accuracy was still rising
# when its 5 epochs ended (53.3, 56.6, 58.65, 59.85%). So: models/hand_classifier.onnx (late fusion:
# person head on the locator's features + hand head) trained further end to end on 24,000 records it never
# saw (hand23's and hand24's train splits, linked into one folder), at the shipped locator's mirror-read
# centres (half located, half labelled, as its recipe), with the auxiliary hand-only loss; then the hand
# head's weight re-chosen on val (fuse_hand.py) and val/test as in hand23.sh. The shipped locator is not
# touched. Baseline: the shipped pair (val 80.70%, test 76.4%). Resumable.
#   the mixed folder: see training/README.md, session 11 (the records of /work/data/synth train seed 1001
#   and /work/data/clutter train seed 1002 index < 12000, and the val split, symlinked)
set -e
cd /work/main
D=${D:-/work/data/mix} C=${C:-/work/data/cache} R=${R:-/work/runs/hand27}
EPOCHS=${EPOCHS:-3} LR=${LR:-0.0005} THREADS=${THREADS:-1}
PY=/usr/bin/python3
stage() { echo "=== $(date -u +%H:%M:%S) $*"; }
RESUME=(); [[ -f $R/classifier/last.pt ]] && RESUME=(--resume $R/classifier/last.pt)
stage "fine-tune the shipped hand classifier"
[[ -f $R/classifier/done ]] || { $PY training/train_hand.py --stage classifier --data $D --cache $C \
  --locator models/hand_locator.onnx --init-from models/hand_classifier.onnx --out $R/classifier \
  --fusion late --aux-weight 1.0 --feature-drop 0 --hand-side 0.45 --no-hand-flip --true-centre-fraction 0.5 \
  --centre-jitter 0.03 --centre-window 2 --mirror-average --epochs $EPOCHS --lr $LR --warmup-steps 50 \
  --no-progress --workers 0 --threads $THREADS "${RESUME[@]}" && touch $R/classifier/done; }
for L in best last; do
  stage "re-weight the hand head of the $L classifier on val, mirror read"
  [[ -f $R/fused_$L/best.pt ]] || $PY training/fuse_hand.py --hand $R/classifier/$L.pt --locator models/hand_locator.onnx \
    --data $D --cache $C --mirror-average --weights 0,0.25,0.5,0.75,1,1.5,2 --out $R/fused_$L
done
pick=$($PY -c "import sys, torch; v = {l: torch.load(f'$R/fused_{l}/best.pt', map_location='cpu')['val']['metric'] for l in ('best', 'last')}; print(max(v, key=v.get)); print(v, file=sys.stderr)")
for split in val test; do
  stage "evaluate the shipped locator with the $pick classifier on $split"
  [[ -f $R/eval_$split.json ]] || $PY training/evaluate.py --data /work/data/synth --split $split --cache $C \
    --hand-locator models/hand_locator.onnx --hand-classifier $R/fused_$pick/best.pt \
    --out-json $R/eval_$split.json --out-md $R/eval_$split.md > /dev/null
done
stage "done"
