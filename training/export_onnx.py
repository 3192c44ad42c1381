#!/usr/bin/python3
"""Export a trained HQ-Net, classifier or hand stage checkpoint to ONNX for OpenCV 4.6 DNN, with its JSON
sidecar, and verify it: cv2.dnn (Debian's OpenCV 4.6, the same library as the C++ side) must match
PyTorch within --tolerance on a random input and on the parity crop, and the parity crop's
attention must be peaked enough that a dropped attention scale would show. Writes the parity
fixture the C++ test reads (test/fixtures/nets/<name>_parity.*).

  /usr/bin/python3 -m training.export_onnx --checkpoint runs/hqnet/best.pt            # -> models/hqnet.onnx/.json
  /usr/bin/python3 -m training.export_onnx --checkpoint runs/gvit/best.pt --metrics eval.json --min-val-accuracy 0.9
  /usr/bin/python3 -m training.export_onnx --checkpoint runs/hand_locator/best.pt     # -> models/hand_locator.*
  /usr/bin/python3 -m training.export_onnx --checkpoint runs/hand_classifier/best.pt --min-val-accuracy 0.9
      (the hand stage: export both nets of one train_hand.py run; urgr_node checks that they fit)
Exits non-zero, replacing nothing, when a check fails (--min-val-accuracy: a classifier or hand
classifier whose checkpoint validated below it is refused).
"""
import argparse
import datetime
import json
import os

import cv2
import onnx
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
from training.urgr_train import degradation
from training.urgr_train.engine import load_checkpoint
from training.urgr_train.export import HAND_CROP_RULE, OPSET, build_sidecar, export_staged, write_sidecar
from training.urgr_train.hand_dataset import mirror_average_of, window_radius_of
from training.urgr_train.hand_models import build_hand_classifier, build_hand_locator
from training.urgr_train.models import build_classifier, build_hqnet
from training.urgr_train.paths import portable_path

TRAINING_ARG_KEYS = ("epochs", "max_steps", "batch_size", "lr", "weight_decay", "warmup_steps", "schedule",
                     "seed", "crop_a", "no_augment", "jpeg_min", "jpeg_max", "degrade_distance", "sr_model",
                     "sr_max_diag", "label_smoothing", "train_split", "val_split", "hand_side", "heat_weight",
                     "true_centre_fraction", "centre_jitter", "no_hand_flip")
HAND_TASKS = ("hand_locator", "hand_classifier")
# Checkpoints whose validation metric is a gesture accuracy (the hand locator's is its hand hit rate).
ACCURACY_TASKS = ("classifier", "hand_classifier")


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", required=True,
                        help="train_hqnet.py / train_gvit.py / train_hand.py (locator or classifier) checkpoint")
    parser.add_argument("--name", help="model name and file stem (default: hqnet, gvit, the baseline's name, "
                                       "hand_locator or hand_classifier)")
    parser.add_argument("--out-dir", default=os.path.join(REPO, "models"), help="where <name>.onnx/.json go")
    parser.add_argument("--fixture-dir", default=os.path.join(REPO, "test", "fixtures", "nets"),
                        help="where the parity fixture goes ('' for none)")
    parser.add_argument("--fixture-image", help="BGR image used as the parity crop (resized to the input); "
                                                "default: a generated stick figure")
    parser.add_argument("--metrics", help="evaluate.py JSON to copy into the sidecar's metrics")
    parser.add_argument("--description", default="", help="free text for the sidecar's training block")
    parser.add_argument("--tolerance", type=float, default=1e-4, help="max abs diff OpenCV vs PyTorch")
    parser.add_argument("--min-scale-sensitivity", type=float, default=10.0,
                        help="fail unless dropping the attention scale moves the parity output by this many tolerances")
    parser.add_argument("--min-val-accuracy", type=float, default=0.0,
                        help="classifiers: refuse the export when the checkpoint's validation accuracy is below "
                             "this (0: no check); a weak classifier in models/ makes urgr_node publish wrong gestures")
    parser.add_argument("--allow-uniform-attention", action="store_true",
                        help="export even when the parity crop's attention is near-uniform (weak parity test)")
    return parser.parse_args(argv)


def check_validation_accuracy(path, state, minimum):
    """Refuses (SystemExit naming the file and the value) a classifier checkpoint whose validation
    accuracy is below `minimum` or unknown; minimum <= 0 checks nothing."""
    if minimum <= 0:
        return
    if state.get("task") not in ACCURACY_TASKS:
        raise SystemExit(f"export_onnx: --min-val-accuracy applies to {' and '.join(ACCURACY_TASKS)} checkpoints, "
                         f"{path} is {state.get('task')!r}")
    accuracy = (state.get("val") or {}).get("metric")
    if accuracy is None or not accuracy >= minimum:
        raise SystemExit(f"export_onnx: {path} has validation accuracy {accuracy} < --min-val-accuracy {minimum}; "
                         f"not exported, nothing replaced")


def hand_crop_of(path, state):
    """(side / box height, centre window radius, locator mirror average) of the hand crop the
    classifier checkpoint was trained (or fused) on."""
    hand_crop = state.get("hand_crop") or {}
    if hand_crop.get("rule", HAND_CROP_RULE) != HAND_CROP_RULE or "side_over_box_height" not in hand_crop:
        raise SystemExit(f"export_onnx: {path} has no {HAND_CROP_RULE!r} hand_crop with side_over_box_height "
                         f"(got {hand_crop!r}); the runtime could not cut its input")
    try:
        return hand_crop["side_over_box_height"], window_radius_of(hand_crop), mirror_average_of(hand_crop)
    except ValueError as e:
        raise SystemExit(f"export_onnx: {path}: {e}")


def main(argv=None):
    args = parse_args(argv)
    state = load_checkpoint(args.checkpoint)
    task = state.get("task")
    if task == "hqnet":
        model, kind = build_hqnet(**state["config"]), "hqnet"
    elif task == "classifier":
        model, kind = build_classifier(state["model_name"], **state["config"]), "classifier"
    elif task in HAND_TASKS:
        build = build_hand_locator if task == "hand_locator" else build_hand_classifier
        model, kind = build(**state["config"]), task
    else:
        raise SystemExit(f"{args.checkpoint}: not a urgr training checkpoint (task {task!r})")
    check_validation_accuracy(args.checkpoint, state, args.min_val_accuracy)
    side_over_box_height, centre_window_radius, locator_mirror_average = (
        hand_crop_of(args.checkpoint, state) if kind == "hand_classifier" else (None, 0, False))
    model.load_state_dict(state["model"])
    model.eval()
    name = args.name or state.get("model_name") or task
    size = model.image_size if kind in HAND_TASKS else state["config"]["image_size"]
    sidecar_path = os.path.join(args.out_dir, f"{name}.json")
    crop = None
    if args.fixture_image:
        crop = cv2.imread(args.fixture_image, cv2.IMREAD_COLOR)
        if crop is None:
            raise SystemExit(f"cannot read --fixture-image {args.fixture_image}")
        crop = cv2.resize(crop, (size, size), interpolation=cv2.INTER_AREA)
    onnx_path, report = export_staged(model, kind, name, args.out_dir, size, args.fixture_dir, "export_onnx",
                                      tolerance=args.tolerance, min_sensitivity_factor=args.min_scale_sensitivity,
                                      allow_uniform=args.allow_uniform_attention, crop=crop)
    saved_args = state.get("args", {})
    training = {"description": args.description, "task": task, "checkpoint": portable_path(args.checkpoint),
                "epoch": state.get("epoch"), "steps": state.get("step"), "data": state.get("data"),
                "hyperparameters": {k: saved_args[k] for k in TRAINING_ARG_KEYS if k in saved_args}}
    if kind == "hqnet":
        training["degradation"] = degradation.description()
    if state.get("sr"):  # train_gvit.py
        training["sr_front"] = state["sr"]
    if state.get("sr_front"):  # train_hand.py --stage locator
        training["sr_front"] = state["sr_front"]
    locator_probe = None
    if state.get("locator"):
        # The locator whose features this classifier was trained on: export it from the same run. Its
        # probe goes to inputs.person_features, where the runtime checks the pair.
        training["locator"] = {k: v for k, v in state["locator"].items() if k != "probe"}
        locator_probe = state["locator"].get("probe")
    if kind == "hand_classifier" and locator_probe is None:
        print(f"export_onnx: {args.checkpoint} records no locator probe (made before it existed): urgr_node will "
              "not be able to check that it runs with its own locator; training/pair_hand_models.py adds it", flush=True)
    if state.get("late_fusion"):  # fuse_hand.py: the hand-only net and the weight chosen on val
        training["late_fusion"] = state["late_fusion"]
    if state.get("refit"):  # refit_fusion.py: the heads refitted on fresh records, and on which
        training["refit"] = state["refit"]
    if state.get("soup"):  # soup_locator.py: the locators whose weights were averaged
        training["soup"] = state["soup"]
    if state.get("ensemble"):  # ensemble_locators.py: the locators read together
        training["ensemble"] = state["ensemble"]
    if state.get("teacher"):  # train_hand.py --teacher: the locator whose guess was distilled into this one
        training["teacher"] = state["teacher"]
    metrics = {"validation": state.get("val"), "best_validation": state.get("best")}
    if args.metrics:
        with open(args.metrics, encoding="utf-8") as f:
            metrics["evaluation"] = json.load(f)
    provenance = {"exported_by": "training/export_onnx.py",
                  "exported_at": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
                  "torch": torch.__version__, "onnx": onnx.__version__, "opset": OPSET,
                  "opencv_checked": cv2.__version__, "opencv_max_abs_diff": report["opencv_max_abs_diff"],
                  "attention_uniformity": report["attention_uniformity"],
                  "attention_scale_sensitivity": report["attention_scale_sensitivity"],
                  "graph_fixes": report["graph_fixes"], "parity_fixture": report["fixture"]}
    sidecar = build_sidecar(name, os.path.basename(onnx_path), onnx_path, kind, size, state["config"],
                            training=training, metrics=metrics, provenance=provenance,
                            crop_a=saved_args.get("crop_a", 6.5), grid=getattr(model, "grid", None),
                            feature_size=getattr(model, "feature_size", None), max_batch=getattr(model, "max_batch", 0),
                            side_over_box_height=side_over_box_height, centre_window_radius=centre_window_radius,
                            locator_mirror_average=locator_mirror_average, locator_probe=locator_probe)
    write_sidecar(sidecar_path, sidecar)
    print(f"wrote {onnx_path} ({os.path.getsize(onnx_path) / 1e6:.2f} MB) and {sidecar_path}"
          + (f"; parity fixture {report['fixture']}" if report["fixture"] else ""))


if __name__ == "__main__":
    main()
