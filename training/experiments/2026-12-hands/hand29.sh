#!/bin/bash
# Hand stage run 29 (prepared in session 12): does a tighter hand crop lift the hand-only net where it
# counts, at the locator's centres? handres.sh found a 0.25 crop learnt faster at the labelled
# centres (+10.9 points at 2-5 m) but missing the hand more often at the located ones. This is
# session 11's hw_narrow run (from scratch on the 24,000 records of /work/data/mix, 4 epochs, the
# shipped hand net's step-2 flags: half located at the shipped locator's mirror-read centres, half
# labelled, jitter 0.03; default trunk) with the crop side SIDE (hw_narrow: 0.45; six-way 47.2% at the
# located centres, 52.6% at the labelled ones, handnet_diag.py), then fused with the shipped locator's
# guess on val (fuse_hand.py; the shipped pair: 80.70%). 1 thread, ~14 min for the net. Resumable.
#   SIDE=0.3 R=/work/runs/hand29 hand29.sh
# hand31 (session 13): the shipped framing with the trunk's cells pooled by attention (handres.sh's
# attn045 learnt hand shapes faster at the labelled centres):
#   SIDE=0.45 POOL=attention R=/work/runs/hand31 hand29.sh
set -e; cd /work/main
SIDE=${SIDE:-0.3} POOL=${POOL:-mean} R=${R:-/work/runs/hand29} THREADS=${THREADS:-1}
D=/work/data/mix C=/work/data/cache PY=/usr/bin/python3
RESUME=(); [[ -f $R/net/last.pt ]] && RESUME=(--resume $R/net/last.pt)
[[ -f $R/net/done ]] || { $PY training/train_hand.py --stage classifier --data $D --cache $C \
  --locator models/hand_locator.onnx --out $R/net --workers 0 --threads $THREADS --fusion concat \
  --aux-weight 1.0 --feature-drop 1.0 --hand-side $SIDE --hand-pool $POOL --no-hand-flip --true-centre-fraction 0.5 --centre-jitter 0.03 \
  --centre-window 2 --mirror-average --epochs 4 --lr 0.002 --warmup-steps 100 --no-progress "${RESUME[@]}" \
  && touch $R/net/done; }
[[ -f $R/handnet.txt ]] || $PY training/experiments/2026-12-hands/handnet_diag.py $R/net/last.pt > $R/handnet.txt
[[ -f $R/fused/best.pt ]] || $PY training/fuse_hand.py --hand $R/net/last.pt --locator models/hand_locator.onnx \
  --data /work/data/synth --cache $C --mirror-average --weights 0,0.25,0.5,1 --out $R/fused
