#!/usr/bin/env bash
# Regenerates the shipped HQ-Net and GViT from nothing: synthetic data, training, held-out evaluation,
# export to models/. Every stage resumes where it stopped (generation skips finished samples, training
# resumes from last.pt), so a run may be split across sessions or machines.
#   training/make_default_models.sh [DATA_DIR] [RUNS_DIR]
# Sizes come from the environment, e.g. TRAIN_COUNT=50000 EPOCHS_GVIT=30 training/make_default_models.sh
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
data=${1:-$root/data/synth}
runs=${2:-$root/runs}
PY=/usr/bin/python3
TRAIN_COUNT=${TRAIN_COUNT:-50000}
VAL_COUNT=${VAL_COUNT:-2000}
TEST_COUNT=${TEST_COUNT:-3000}
WORKERS=${WORKERS:-2}
EPOCHS_HQNET=${EPOCHS_HQNET:-10}
EPOCHS_GVIT=${EPOCHS_GVIT:-30}
EXPORT=${EXPORT:-1}
mkdir -p "$data" "$runs"
stage() { echo "=== $(date -u +%H:%M:%S) $*"; }

# Seeds fix the datasets: 1000 train, 2000 val, 3000 test (backgrounds are split as well). The
# held-out splits come first so that training can start on a partly generated train split.
stage "generate val ($VAL_COUNT)";     nice -n 10 $PY "$root/training/synth/generate.py" --out "$data" --split val --seed 2000 --count "$VAL_COUNT" --workers "$WORKERS"
stage "generate test ($TEST_COUNT)";   nice -n 10 $PY "$root/training/synth/generate.py" --out "$data" --split test --seed 3000 --count "$TEST_COUNT" --workers "$WORKERS"
stage "generate train ($TRAIN_COUNT)"; nice -n 10 $PY "$root/training/synth/generate.py" --out "$data" --split train --seed 1000 --count "$TRAIN_COUNT" --workers "$WORKERS"
[[ "${GENERATE_ONLY:-0}" == 1 ]] && { stage "generated only (GENERATE_ONLY=1)"; exit 0; }

resume() { [[ -f "$1/last.pt" ]] && echo "--resume $1/last.pt" || true; }
stage "train HQ-Net"
# shellcheck disable=SC2046
nice -n 10 $PY "$root/training/train_hqnet.py" --data "$data" --out "$runs/hqnet" --epochs "$EPOCHS_HQNET" $(resume "$runs/hqnet")
stage "train GViT on HQ-Net output"
# shellcheck disable=SC2046
nice -n 10 $PY "$root/training/train_gvit.py" --data "$data" --out "$runs/gvit" --epochs "$EPOCHS_GVIT" \
  --sr-model hqnet --hqnet-checkpoint "$runs/hqnet/best.pt" $(resume "$runs/gvit")
stage "evaluate on the held-out test split"
nice -n 10 $PY "$root/training/evaluate.py" --data "$data" --split test --classifier "$runs/gvit/best.pt" \
  --sr-model hqnet --hqnet-checkpoint "$runs/hqnet/best.pt" --out-json "$runs/eval.json" --out-md "$runs/eval.md"
if [[ "$EXPORT" == 1 ]]; then
  stage "export to models/"
  $PY "$root/training/export_onnx.py" --checkpoint "$runs/hqnet/best.pt" --metrics "$runs/eval.json" \
    --description "HQ-Net trained on urgr synthetic data ($TRAIN_COUNT train samples, seed 1000)"
  $PY "$root/training/export_onnx.py" --checkpoint "$runs/gvit/best.pt" --name gvit --metrics "$runs/eval.json" \
    --description "GViT trained on urgr synthetic data ($TRAIN_COUNT train samples, seed 1000)"
fi
stage "done: $runs/eval.md"
