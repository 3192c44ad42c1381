#!/bin/bash
# After hand14 (session 7): the late-fusion classifier on hand14's locator (hand15's hand-only net,
# its weight chosen on val by fuse_hand.py), then the hand stage on val and on the held-out test split,
# with no SR, bicubic, and (when the run exists) the HQ-Net of hqnet50k in front of the locator.
# Export to models/ is done by hand after reading the numbers (models/README.md 'Training').
# HQ=none skips the HQ-Net row (e.g. while that run is still training); rerun later for it alone.
set -e
cd /work/main
D=/work/data/synth C=/work/data/cache/snap1 R=/work/runs/hand14 HQ=${HQ:-/work/runs/hqnet50k/hqnet/best.pt}
PY=/usr/bin/python3
stage() { echo "=== $(date -u +%H:%M:%S) $*"; }
stage "fuse"
[[ -f $R/fused/best.pt ]] || $PY training/fuse_hand.py --hand /work/runs/hand15/hand/best.pt \
  --locator $R/locator/best.pt --data $D --cache $C --out $R/fused
H=(--data "$D" --cache "$C" --hand-locator "$R/locator/best.pt" --hand-classifier "$R/fused/best.pt")
for split in val test; do
  stage "evaluate $split"
  [[ -f $R/eval_$split.json ]] || $PY training/evaluate.py "${H[@]}" --split $split \
    --out-json $R/eval_$split.json --out-md $R/eval_$split.md > /dev/null
done
stage "evaluate test, bicubic person crop"
[[ -f $R/eval_test_bicubic.json ]] || $PY training/evaluate.py "${H[@]}" --split test --sr-model bicubic \
  --out-json $R/eval_test_bicubic.json --out-md $R/eval_test_bicubic.md > /dev/null
if [[ -f $HQ ]]; then
  stage "evaluate test, HQ-Net front ($HQ)"
  $PY training/evaluate.py "${H[@]}" --split test --sr-model hqnet --hqnet-checkpoint $HQ \
    --out-json $R/eval_test_hqnet.json --out-md $R/eval_test_hqnet.md > /dev/null
fi
stage "done"
