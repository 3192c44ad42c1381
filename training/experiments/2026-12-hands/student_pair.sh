#!/bin/bash
# Session 19: make a one-locator student (distill.sh) into a hand-stage pair and read it on val only,
# beside the shipped two-locator pair, so the ship decision is taken on val (test stays unread until a
# student is chosen). Steps: the hand term weighed for the student (fuse_hand.py on val, mirror read,
# the session-8 hand-only head as for the ensemble), then evaluate.py of the fused pair on val, and of
# the shipped pair on the same records.
#   STUDENT=/work/runs/distill2/locator/last.pt OUT=/work/runs/distill2 \
#     training/experiments/2026-12-hands/student_pair.sh
set -e
cd "$(dirname "$0")/../../.."
V=${V:-/work/data/synth} C=${C:-/work/data/cache} STUDENT=${STUDENT:?the student locator checkpoint}
OUT=${OUT:?a run folder} THREADS=${THREADS:-2} WEIGHTS=${WEIGHTS:-0,0.05,0.1,0.2,0.3,0.5}
HAND=${HAND:-models/single_locator/hand_classifier.onnx}  # session 8's: its hand-only head is hand18's
PY=/usr/bin/python3
stage() { echo "=== $(date -u +%H:%M:%S) $*"; }
stage "the hand term for the student ($HAND's hand-only head; weights $WEIGHTS, on val)"
$PY training/fuse_hand.py --hand "$HAND" --locator "$STUDENT" --data $V --cache $C --mirror-average \
  --weights $WEIGHTS --threads $THREADS --out $OUT/fused
stage "the student pair on val"
$PY training/evaluate.py --data $V --split val --cache $C --hand-locator "$STUDENT" \
  --hand-classifier $OUT/fused/best.pt --threads $THREADS --out-json $OUT/eval_val.json \
  --out-md $OUT/eval_val.md --out-probabilities $OUT/val.npy | tail -12
[[ -f $OUT/shipped_val.npy ]] || {
  stage "the shipped pair on val (same records)"
  $PY training/evaluate.py --data $V --split val --cache $C --hand-locator models/hand_locator.onnx \
    --hand-classifier models/hand_classifier.onnx --threads $THREADS --out-json $OUT/shipped_val.json \
    --out-probabilities $OUT/shipped_val.npy | tail -3
}
stage "the student pair against the shipped pair, record by record (val)"
$PY - "$V" $OUT/val.npy $OUT/shipped_val.npy <<'EOF'
import json, os, sys
import numpy as np
sys.path.insert(0, "training"); sys.path.insert(0, "training/experiments/2026-12-hands")
from urgr_train import GESTURES
from diag_common import BIN_HEADER, paired, per_bin
with open(os.path.join(sys.argv[1], "labels.jsonl")) as f:
    records = [r for r in map(json.loads, f) if r.get("split") == "val"]
labels = np.array([GESTURES.index(r["gesture"]) for r in records])
distances = [r["distance_m"] for r in records]
student, shipped = (np.load(p).argmax(1) == labels for p in sys.argv[2:4])
print(f"val ({len(labels)}), accuracy overall, then per bin {BIN_HEADER}")
for name, right in (("student pair", student), ("shipped pair", shipped)):
    print(f"  {name}: {100 * right.mean():.2f}%  ({per_bin(right.tolist(), distances)})")
print("  student against shipped:", paired(student.tolist(), shipped.tolist()))
EOF
stage "done"
