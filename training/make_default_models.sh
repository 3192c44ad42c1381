#!/usr/bin/env bash
# Regenerates the shipped gesture models from nothing: synthetic data, training, held-out evaluation,
# export to models/. CLASSIFIER=hand (the default) trains the hand stage (hand locator + hand
# classifier, train_hand.py; training/README.md 'Hand stage'); CLASSIFIER=gvit the paper's HQ-Net + GViT. Every stage resumes where it stopped (generation skips finished samples, training
# resumes from last.pt), so a run may be stopped and restarted, or moved to another machine.
#   training/make_default_models.sh [DATA_DIR] [RUNS_DIR] [CACHE_DIR]
# Sizes come from the environment, e.g. TRAIN_COUNT=50000 EPOCHS_GVIT=30 training/make_default_models.sh
# ENSEMBLE=1 (hand stage) goes on to the shipped form: a second, wider locator (on DATA_B's train split,
# default DATA's), the two joined and fused, the one-locator pair exported to EXPORT_DIR/single_locator
# and the pair of two to EXPORT_DIR, and the quick read's threshold chosen on val into EXPORT_DIR's
# recognizer.json. EXPORT_DIR (default models/) and FIXTURE_DIR (default test/fixtures/nets) say where
# the exported files and their parity fixtures go.
# INIT_DIR=models (with ENSEMBLE=1) fine-tunes the models exported there instead of training from
# scratch: each locator and the hand net start from its exported weights (member B out of the
# two-locator file, train_hand.py --init-member), at FINE_TUNE_LR for EPOCHS_LOCATOR and EPOCHS_HAND_LOCATED
# epochs; the hand net skips its labelled-centre step (it knows hand shapes) and trains in its exported
# late-fused form. For a new rendered figure or a lab's recordings with hand boxes, in hours, not days.
# CACHE_DIR (default: beside DATA_DIR, .../cache) holds the crop caches (~80 KB per sample) and the
# GViT's SR memo (SR_MEMO_DRAWS x 28 KB per train sample); training/README.md 'Speed on a CPU'.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
# The training code is one package run as modules (python3 -m training.NAME) from the repository.
export PYTHONPATH="$root${PYTHONPATH:+:$PYTHONPATH}"
data=${1:-$root/data/synth}
runs=${2:-$root/runs}
cache=${3:-$(dirname "$data")/cache}
PY=/usr/bin/python3
TRAIN_COUNT=${TRAIN_COUNT:-50000}
VAL_COUNT=${VAL_COUNT:-2000}
TEST_COUNT=${TEST_COUNT:-3000}
WORKERS=${WORKERS:-2}
# The zoomed pair beside each frame (HQ-Net's training target): the hand stage needs none (HR_SIZE=0).
HR_SIZE=${HR_SIZE:-256}
EPOCHS_HQNET=${EPOCHS_HQNET:-10}
EPOCHS_GVIT=${EPOCHS_GVIT:-30}
SR_MEMO_DRAWS=${SR_MEMO_DRAWS:-3}
EXPORT=${EXPORT:-1}
MIN_EXPORT_VAL_ACC=${MIN_EXPORT_VAL_ACC:-0.9}   # a weaker classifier is kept in RUNS_DIR, not shipped
CLASSIFIER=${CLASSIFIER:-hand}
ENSEMBLE=${ENSEMBLE:-0}
EXPORT_DIR=${EXPORT_DIR:-$root/models}
FIXTURE_DIR=${FIXTURE_DIR:-$root/test/fixtures/nets}
# The rendered figure's version (synth generate.py --figure): the shipped models were trained on figure 1.
FIGURE=${FIGURE:-1}
# The locator: the wider net (stem 48,96; deep 160,256) from scratch in one 16-epoch cosine schedule
# (the default width levelled off at ~73.5% val; docs/EXPERIMENTS.md section 2). The hand-only net:
# 1 epoch at the labelled hand centres, then 4 on half located centres; fuse_hand.py chooses its
# weight on val with the locator read as the mean of the crop and its mirror image (--mirror-average).
# This is the one-locator pair of models/single_locator/; the shipped two-locator ensemble adds a
# second locator and two joining steps (models/README.md 'Training').
EPOCHS_LOCATOR=${EPOCHS_LOCATOR:-16}
LOCATOR_ARCH=${LOCATOR_ARCH:---stem-channels 48,96 --deep-channels 160,256}
EPOCHS_HAND=${EPOCHS_HAND:-1}
EPOCHS_HAND_LOCATED=${EPOCHS_HAND_LOCATED:-4}
INIT_DIR=${INIT_DIR:-}
FINE_TUNE_LR=${FINE_TUNE_LR:-0.0005}
if [[ -n "$INIT_DIR" && "$ENSEMBLE" != 1 ]]; then echo "INIT_DIR fine-tunes the shipped two-locator form: set ENSEMBLE=1" >&2; exit 2; fi
# From scratch or from INIT_DIR's exported models: the start and the schedule of each training step.
if [[ -n "$INIT_DIR" ]]; then
  START_A=(--init-from "$INIT_DIR/single_locator/hand_locator.onnx" --lr "$FINE_TUNE_LR" --warmup-steps 50)
  START_B=(--init-from "$INIT_DIR/hand_locator.onnx" --init-member 1 --lr "$FINE_TUNE_LR" --warmup-steps 50)
  ORIGIN="fine-tuned from the pair then in $(basename "$INIT_DIR")/ on urgr synthetic data"
else
  START_A=(--lr 0.002 --warmup-steps 200)
  START_B=(--lr 0.002 --warmup-steps 200)
  ORIGIN="trained on urgr synthetic data"
fi
mkdir -p "$data" "$runs"
stage() { echo "=== $(date -u +%H:%M:%S) $*"; }

# Seeds fix the datasets: 1000 train, 2000 val, 3000 test (backgrounds are split as well). The
# held-out splits come first so that training can start on a partly generated train split.
stage "generate val ($VAL_COUNT)";     nice -n 10 $PY -m training.synth.generate --out "$data" --split val --seed 2000 --count "$VAL_COUNT" --workers "$WORKERS" --figure "$FIGURE" --hr-size "$HR_SIZE"
stage "generate test ($TEST_COUNT)";   nice -n 10 $PY -m training.synth.generate --out "$data" --split test --seed 3000 --count "$TEST_COUNT" --workers "$WORKERS" --figure "$FIGURE" --hr-size "$HR_SIZE"
stage "generate train ($TRAIN_COUNT)"; nice -n 10 $PY -m training.synth.generate --out "$data" --split train --seed 1000 --count "$TRAIN_COUNT" --workers "$WORKERS" --figure "$FIGURE" --hr-size "$HR_SIZE"
[[ "${GENERATE_ONLY:-0}" == 1 ]] && { stage "generated only (GENERATE_ONLY=1)"; exit 0; }

resume() { [[ -f "$1/last.pt" ]] && echo "--resume $1/last.pt" || true; }
if [[ "$CLASSIFIER" == hand ]]; then
  # The hand stage builds its own crop cache (regions wide enough for the hand crops) on first use.
  stage "train the hand locator"
  # shellcheck disable=SC2046,SC2086  # resume and LOCATOR_ARCH are split into words on purpose
  nice -n 10 $PY -m training.train_hand --stage locator --data "$data" --cache "$cache" \
    --out "$runs/hand_locator" --epochs "$EPOCHS_LOCATOR" $LOCATOR_ARCH "${START_A[@]}" \
    --workers 1 --no-progress $(resume "$runs/hand_locator")
  # A hand-only net (locator features dropped; its auxiliary head is the hand crop alone): first at
  # the labelled hand centres, where it learns hand shapes, then on half the locator's window-mean
  # centres, what the runtime gives it.
  hand_net=(--stage classifier --data "$data" --cache "$cache" --locator "$runs/hand_locator/best.pt"
            --workers 1 --aux-weight 1.0 --hand-side 0.45 --no-hand-flip --no-progress)
  located=(--epochs "$EPOCHS_HAND_LOCATED" --true-centre-fraction 0.5 --centre-jitter 0.03 --centre-window 2
           --warmup-steps 50)
  if [[ -n "$INIT_DIR" ]]; then
    # The exported hand net is late-fused (its hand head beside the locator's guess, which starts
    # again as the new locator's own); the hand-only loss keeps the hand head readable alone for fuse_hand.
    stage "fine-tune the hand net on the located hand centres"
    # shellcheck disable=SC2046
    nice -n 10 $PY -m training.train_hand "${hand_net[@]}" --fusion late --out "$runs/hand_only" "${located[@]}" \
      --init-from "$INIT_DIR/single_locator/hand_classifier.onnx" --lr "$FINE_TUNE_LR" $(resume "$runs/hand_only")
  else
    hand_only=("${hand_net[@]}" --epochs "$EPOCHS_HAND" --fusion concat --feature-drop 1.0)
    stage "train the hand-only net at the labelled hand centres"
    # shellcheck disable=SC2046
    nice -n 10 $PY -m training.train_hand "${hand_only[@]}" --out "$runs/hand_only_labelled" \
      --true-centre-fraction 1.0 --centre-jitter 0 $(resume "$runs/hand_only_labelled")
    stage "continue it on the located hand centres"
    # shellcheck disable=SC2046
    nice -n 10 $PY -m training.train_hand "${hand_only[@]}" --out "$runs/hand_only" "${located[@]}" \
      --init-from "$runs/hand_only_labelled/best.pt" --lr 0.001 $(resume "$runs/hand_only")
  fi
  stage "fuse it with the locator's guess (the hand weight chosen on val)"
  nice -n 10 $PY -m training.fuse_hand --hand "$runs/hand_only/best.pt" --locator "$runs/hand_locator/best.pt" \
    --data "$data" --cache "$cache" --mirror-average --out "$runs/hand_classifier"
  for split in val test; do
    stage "evaluate the hand stage on $split"
    nice -n 10 $PY -m training.evaluate --data "$data" --split $split --cache "$cache" \
      --hand-locator "$runs/hand_locator/best.pt" --hand-classifier "$runs/hand_classifier/best.pt" \
      --out-json "$runs/eval_hand_$split.json" --out-md "$runs/eval_hand_$split.md"
  done
  # Where the one-locator pair goes: models/ itself, or its single_locator/ beside the pair of two.
  # Their parity fixtures likewise: FIXTURE_DIR, or its single_locator/.
  single_dir=$EXPORT_DIR; single_fixtures=$FIXTURE_DIR
  [[ "$ENSEMBLE" == 1 ]] && single_dir=$EXPORT_DIR/single_locator && single_fixtures=$FIXTURE_DIR/single_locator
  export_pair() {  # export_pair LOCATOR CLASSIFIER METRICS DIR WHAT FIXTURES
    mkdir -p "$4" "$6"
    stage "export $5 to $4 (the classifier first: below MIN_EXPORT_VAL_ACC=$MIN_EXPORT_VAL_ACC nothing is exported)"
    $PY -m training.export_onnx --checkpoint "$2" --name hand_classifier --metrics "$3" --out-dir "$4" \
      --fixture-dir "$6" --min-val-accuracy "$MIN_EXPORT_VAL_ACC" \
      --description "hand classifier ($5) $ORIGIN (figure $FIGURE, seed 1000)"
    $PY -m training.export_onnx --checkpoint "$1" --name hand_locator --metrics "$3" --out-dir "$4" \
      --fixture-dir "$6" --description "hand locator ($5) $ORIGIN (figure $FIGURE, seed 1000)"
  }
  [[ "$EXPORT" == 1 ]] && export_pair "$runs/hand_locator/best.pt" "$runs/hand_classifier/best.pt" \
    "$runs/eval_hand_test.json" "$single_dir" "the one-locator pair" "$single_fixtures"
  if [[ "$ENSEMBLE" == 1 ]]; then
    data_b=${DATA_B:-$data}
    stage "train the second locator (deep stages 256,384) on $data_b"
    # shellcheck disable=SC2046
    nice -n 10 $PY -m training.train_hand --stage locator --data "$data_b" --cache "${CACHE_B:-$cache}" \
      --out "$runs/locator_b" --epochs "$EPOCHS_LOCATOR" --stem-channels 48,96 --deep-channels 256,384 \
      "${START_B[@]}" --workers 1 --no-progress $(resume "$runs/locator_b")
    stage "join the two locators (the heat map member A's alone) and fuse the hand-only net with them"
    nice -n 10 $PY -m training.ensemble_locators --locators "$runs/hand_locator/best.pt" "$runs/locator_b/best.pt" \
      --heatmap-weights 1,0 --data "$data" --cache "$cache" --mirror-average --out "$runs/ensemble"
    nice -n 10 $PY -m training.fuse_hand --hand "$runs/hand_classifier/best.pt" --locator "$runs/ensemble/best.pt" \
      --data "$data" --cache "$cache" --mirror-average --weights 0,0.1,0.2,0.3,0.5,1 --out "$runs/fused"
    for split in val test; do
      stage "evaluate the two-locator stage and the quick read's pair on $split"
      nice -n 10 $PY -m training.evaluate --data "$data" --split $split --cache "$cache" \
        --hand-locator "$runs/ensemble/best.pt" --hand-classifier "$runs/fused/best.pt" \
        --out-probabilities "$runs/full_$split.npy" --out-json "$runs/eval_ensemble_$split.json" \
        --out-md "$runs/eval_ensemble_$split.md"
      nice -n 10 $PY -m training.evaluate --data "$data" --split $split --cache "$cache" --mirror-read off \
        --hand-locator "$runs/hand_locator/best.pt" --hand-classifier "$runs/hand_classifier/best.pt" \
        --out-probabilities "$runs/quick_$split.npy" --out-json "$runs/eval_quick_$split.json"
    done
    if [[ "$EXPORT" == 1 ]]; then
      export_pair "$runs/ensemble/best.pt" "$runs/fused/best.pt" "$runs/eval_ensemble_test.json" "$EXPORT_DIR" \
        "the two-locator pair" "$FIXTURE_DIR"
      stage "the quick read's threshold, chosen on val, into $EXPORT_DIR/recognizer.json"
      $PY -m training.tools.quick_read_threshold --data "$data" --split val --quick "$runs/quick_val.npy" \
        --full "$runs/full_val.npy" --write-manifest "$EXPORT_DIR/recognizer.json"
    fi
    $PY -m training.tools.quick_read_threshold --data "$data" --split test --quick "$runs/quick_test.npy" \
      --full "$runs/full_test.npy" --out-json "$runs/quick_read_test.json"
    stage "done: $runs/eval_ensemble_test.md, $runs/quick_read_test.json"
    exit 0
  fi
  stage "done: $runs/eval_hand_test.md"
  exit 0
fi

# Every frame decoded once (a no-op when the caches match the labels and images).
stage "crop caches in $cache"
nice -n 10 $PY -m training.cache_crops --data "$data" --cache "$cache" --split train val test --workers "$WORKERS"
stage "train HQ-Net"
# shellcheck disable=SC2046
nice -n 10 $PY -m training.train_hqnet --data "$data" --out "$runs/hqnet" --epochs "$EPOCHS_HQNET" \
  --cache "$cache" --workers 1 $(resume "$runs/hqnet")
stage "train GViT on HQ-Net output (HQ-Net run once on $SR_MEMO_DRAWS augmentation draws)"
# shellcheck disable=SC2046
nice -n 10 $PY -m training.train_gvit --data "$data" --out "$runs/gvit" --epochs "$EPOCHS_GVIT" \
  --sr-model hqnet --hqnet-checkpoint "$runs/hqnet/best.pt" --cache "$cache" --workers 0 \
  --sr-memo-draws "$SR_MEMO_DRAWS" $(resume "$runs/gvit")
stage "evaluate on the held-out test split"
nice -n 10 $PY -m training.evaluate --data "$data" --split test --classifier "$runs/gvit/best.pt" \
  --sr-model hqnet --hqnet-checkpoint "$runs/hqnet/best.pt" --cache "$cache" \
  --out-json "$runs/eval.json" --out-md "$runs/eval.md"
if [[ "$EXPORT" == 1 ]]; then
  stage "export to models/ (GViT first: below MIN_EXPORT_VAL_ACC=$MIN_EXPORT_VAL_ACC validation accuracy nothing is exported)"
  $PY -m training.export_onnx --checkpoint "$runs/gvit/best.pt" --name gvit --metrics "$runs/eval.json" \
    --min-val-accuracy "$MIN_EXPORT_VAL_ACC" \
    --description "GViT trained on urgr synthetic data ($TRAIN_COUNT train samples, seed 1000)"
  $PY -m training.export_onnx --checkpoint "$runs/hqnet/best.pt" --metrics "$runs/eval.json" \
    --description "HQ-Net trained on urgr synthetic data ($TRAIN_COUNT train samples, seed 1000)"
fi
stage "done: $runs/eval.md"
