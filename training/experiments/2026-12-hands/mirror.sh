#!/bin/bash
# Session 8: the shipped pair (hand14's locator, hand15's hand-only net) with the locator read as the
# mean of the person crop and its mirror image (fuse_hand.py --mirror-average: w chosen on val under
# that reading), then the hand stage on val and on the held-out test split. HAND=... picks another
# hand-only net (e.g. hand18's), L=... another locator (e.g. hand19's), R=... another output folder.
# Resumable: finished steps are skipped. Session 8 ran: (default) -> mirror; HAND=hand18 -> mirror18;
# HAND=hand18 L=hand19/locator/last.pt -> mirror19.
set -e
cd /work/main
D=/work/data/synth C=/work/data/cache/snap1 L=${L:-/work/runs/hand14/locator/best.pt}
R=${R:-/work/runs/mirror} HAND=${HAND:-/work/runs/hand15/hand/best.pt}
PY=/usr/bin/python3
stage() { echo "=== $(date -u +%H:%M:%S) $*"; }
stage "fuse $HAND, mirror average"
[[ -f $R/fused/best.pt ]] || $PY training/fuse_hand.py --hand "$HAND" --locator $L --data $D --cache $C \
  --mirror-average --out $R/fused
H=(--data "$D" --cache "$C" --hand-locator "$L" --hand-classifier "$R/fused/best.pt")
for split in val test; do
  stage "evaluate $split"
  [[ -f $R/eval_$split.json ]] || $PY training/evaluate.py "${H[@]}" --split $split \
    --out-json $R/eval_$split.json --out-md $R/eval_$split.md > /dev/null
done
stage "done"
