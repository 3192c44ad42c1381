#!/usr/bin/python3
"""Record in an exported hand classifier's sidecar which hand locator it was fused for, for
classifiers exported before export_onnx.py did so itself:

  /usr/bin/python3 -m training.pair_hand_models --locator models/hand_locator.onnx \
      --classifier models/hand_classifier.onnx

The classifier reads the locator's features; another locator's features (a retrained one, or one of
another run) mean nothing to it even when their count matches, and the gestures would be garbage.
This writes `inputs.person_features.locator_probe` (urgr_train/hand_stage.py locator_probe: the
locator's features on a probe image both sides draw) into the classifier's sidecar; urgr::HandStage
and evaluate.py then refuse any other locator. Run it only on a pair that belongs together (the
classifier fused for that locator: its sidecar's training.locator says which run). A sidecar that
already records a probe is never changed: one that fits is left as it is, one that does not is refused.
Nothing but that block changes; the ONNX graph is not touched."""
import argparse
import json

from training.urgr_train.export import write_sidecar
from training.urgr_train.hand_stage import load_hand_checkpoint, locator_probe, probe_difference
from training.urgr_train.onnx_import import is_onnx, sidecar_path


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--locator", required=True, help="the exported hand locator (.onnx with its sidecar)")
    parser.add_argument("--classifier", required=True, help="the exported hand classifier fused for it (.onnx)")
    args = parser.parse_args(argv)
    for flag, path in (("--locator", args.locator), ("--classifier", args.classifier)):
        if not is_onnx(path):
            parser.error(f"{flag} {path}: an exported .onnx (with its .json sidecar) is needed")
    return args


def main(argv=None):
    args = parse_args(argv)
    locator, _ = load_hand_checkpoint(args.locator, "hand_locator")
    path = sidecar_path(args.classifier)
    try:
        with open(path, encoding="utf-8") as f:
            sidecar = json.load(f)
        features = sidecar["inputs"]["person_features"]
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise SystemExit(f"pair_hand_models: {path}: not a hand classifier sidecar ({err})")
    if features.get("size") != locator.feature_size:
        raise SystemExit(f"pair_hand_models: {path} takes {features.get('size')} person features, "
                         f"{args.locator} gives {locator.feature_size}")
    if features.get("locator_probe") is not None:
        difference, allowed = probe_difference(locator, features["locator_probe"])
        if not difference <= allowed:
            raise SystemExit(f"pair_hand_models: {path} already records another locator (features on the probe "
                             f"differ by {difference:.3g}, allowed {allowed:.3g}); nothing written")
        print(f"{path} already records {args.locator} (features within {difference:.2g}); nothing written")
        return
    features["locator_probe"] = locator_probe(locator)
    write_sidecar(path, sidecar)
    print(f"{path}: recorded {args.locator}'s features on the locator probe")


if __name__ == "__main__":
    main()
