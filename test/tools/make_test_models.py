#!/usr/bin/python3
"""Make small, randomly initialised (seeded) but valid HQ-Net, GViT and hand stage (hand locator,
hand classifier) ONNX models with sidecars and parity fixtures, for C++ tests that need "a model",
not a trained one. Every model is verified in cv2.dnn against PyTorch (max abs diff <= 1e-4) before
it is written, and its attention is sharpened so that the parity fixtures would reveal a dropped
attention scale. Also writes hand_crop_cases.json: the Python hand crop rule (urgr_train/crop.py) on
a seeded frame, rectangles and pixels, for the C++ rule to match.

  /usr/bin/python3 test/tools/make_test_models.py OUT_DIR [--seed 0] [--size 32]
  /usr/bin/python3 test/tools/make_test_models.py OUT_DIR --default-architecture   # shipped sizes/widths
  /usr/bin/python3 test/tools/make_test_models.py models --default-architecture --fixture-dir test/fixtures/nets \
      --no-hand-stage   (untrained HQ-Net and GViT placeholders, no hand stage)
Writes OUT_DIR/{hqnet,gvit,hand_locator,hand_classifier}.onnx + .json (and cnn_mirror, a small CNN
whose sidecar asks for the mirror read, unless --default-architecture), OUT_DIR/<name>_parity.* (see
training/README.md) and OUT_DIR/hand_crop_cases.json + hand_crop_*.png.
"""
import argparse
import json
import os
import time

import numpy as np
import torch

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from training.urgr_train.export import build_sidecar, export_and_verify, sharpen_attention, write_sidecar
from training.urgr_train.crop import crop_hand, crop_person, hand_rect
from training.urgr_train.hand_dataset import heat_peak_point
from training.urgr_train.hand_stage import locator_probe
from training.urgr_train.hand_models import (DEFAULT_HAND_CLASSIFIER, DEFAULT_HAND_LOCATOR, DEFAULT_HAND_SIDE,
                                    build_hand_classifier, build_hand_locator)
from training.urgr_train.models import DEFAULT_GVIT, DEFAULT_HQNET, build_classifier, build_hqnet

TINY_GVIT = {"gcn_channels": [4, 8], "patch": 8, "dim": 16, "depth": 1, "heads": 2, "mlp_ratio": 2.0,
             "dropout": 0.0, "vit_dropout": 0.0, "pool": "cls"}
# A second kind of classifier, exported with the mirror read in its sidecar.
TINY_CNN = {"cnn_channels": [4, 8, 8, 8, 8], "dropout": 0.0}
TINY_HQNET = {"width": 4, "edge_width": 4, "latent": [4, 8, 8], "attn_heads": 2, "dropout": 0.0}
# Grid 8, 12 features; the classifier's 16-px input is smaller than most hand crops (area) and larger
# than some (bilinear), so the tests see both resize paths.
TINY_HAND_LOCATOR = {"image_size": 32, "stem_channels": [4, 8], "deep_channels": [8, 12]}
# The locator as the paper's GViT (grid 8, 4 x 4 tokens): OpenCV runs it one image at a time.
TINY_GVIT_HAND_LOCATOR = {"arch": "gvit", "image_size": 32, "gvit": {"gcn_channels": [4, 8], "patch": 8, "dim": 16,
                                                                     "depth": 1, "heads": 2, "gcn_dropout": 0.0,
                                                                     "vit_dropout": 0.0}}
TINY_HAND_CLASSIFIER = {"image_size": 16, "channels": [4, 8, 8, 8], "hidden": 8, "dropout": 0.0}
ATTENTION_GAIN = 64.0
# The test hand classifier takes window-mean centres (as the shipped one may), so the whole-stage
# parity test covers that rule; the arg-max rule is covered by the unit tests of urgr::heatPeakPoint.
TEST_CENTRE_WINDOW = 2

# (centre, box height, side_over_box_height, output size) on a 64 x 48 frame: inside, every edge and
# corner past the frame, a square larger than the frame, halves in both roundings, the 1-px minimum,
# no resize, shrinking (area) and growing (bilinear).
HAND_CROP_FRAME = (64, 48)
HAND_CROP_CASES = [
    ((30.0, 20.0), 40.0, 0.5, 16), ((30.3, 20.7), 30.0, 0.28, 16), ((31.0, 24.0), 32.0, 0.5, 16),
    ((2.0, 3.0), 40.0, 0.5, 16), ((62.5, 46.5), 40.0, 0.5, 16), ((1.0, 24.0), 25.0, 0.4, 12),
    ((40.0, 47.9), 25.0, 0.4, 12), ((63.9, 0.1), 60.0, 0.3, 20), ((32.0, 24.0), 200.0, 0.5, 16),
    ((20.0, 16.0), 38.0, 0.25, 16), ((20.25, 16.75), 18.0, 0.5, 16), ((10.0, 10.0), 10.0, 0.01, 4),
    ((5.5, 40.5), 9.0, 1.0, 9), ((0.0, 0.0), 12.0, 1.0, 5), ((64.0, 48.0), 12.0, 1.0, 30),
    ((2.5, 1.5), 20.0, 0.5, 16),  # cx - side/2 = -2.5 -> x0 -2 (std::round and Python's round differ)
]


def randomise(model, seed):
    """Random weights everywhere (also the zero-initialised HQ-Net output conv) and random BatchNorm
    statistics, so every layer, including the folded BatchNorms, shows up in the output."""
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for module in model.modules():
            if isinstance(module, torch.nn.BatchNorm2d):
                module.running_mean.copy_(torch.rand(module.num_features, generator=generator) * 0.4 - 0.2)
                module.running_var.copy_(torch.rand(module.num_features, generator=generator) + 0.5)
                module.weight.copy_(torch.rand(module.num_features, generator=generator) + 0.5)
                module.bias.copy_(torch.rand(module.num_features, generator=generator) * 0.2 - 0.1)
        if hasattr(model, "out"):
            model.out.weight.copy_(torch.randn(model.out.weight.shape, generator=generator) * 0.1)
            model.out.bias.copy_(torch.randn(model.out.bias.shape, generator=generator) * 0.05)
    return model


def write_hand_crop_cases(out_dir, seed):
    """hand_crop_cases.json + the frame and each case's expected crop as PNG (lossless)."""
    import cv2
    width, height = HAND_CROP_FRAME
    frame = np.random.default_rng(seed).integers(0, 256, (height, width, 3), dtype=np.uint8)
    cv2.imwrite(os.path.join(out_dir, "hand_crop_frame.png"), frame)
    cases = []
    for index, (centre, box_height, k, size) in enumerate(HAND_CROP_CASES):
        rect = hand_rect(centre, box_height, k)
        png = f"hand_crop_{index:02d}.png"
        cv2.imwrite(os.path.join(out_dir, png), crop_hand(frame, rect, size))
        cases.append({"centre": list(centre), "box_height": box_height, "side_over_box_height": k, "size": size,
                      "rect": list(rect), "crop_png": png})
    doc = {"format": "urgr-hand-crop-cases", "version": 1, "frame_png": "hand_crop_frame.png",
           "frame": [width, height], "reference": "training/urgr_train/crop.py hand_rect + crop_hand",
           "cases": cases}
    with open(os.path.join(out_dir, "hand_crop_cases.json"), "w", encoding="utf-8") as f:
        json.dump(doc, f, indent=2)
        f.write("\n")


def write_hand_stage_case(out_dir, locator, classifier, side_over_box_height, seed, mirror_average=False):
    """hand_stage_case.json: the whole hand stage in PyTorch on a seeded frame whose person box is the
    whole frame (the Recognizer without a detector): the hand square and the logits the C++ side must
    give, the centre by the window-mean rule (TEST_CENTRE_WINDOW). Frames whose heat-map peak is
    within 1e-3 of the runner-up are skipped (float noise could move an argmax that close).
    mirror_average: hand_stage_case_mirror.json, the locator read with its mirror image
    (hand_stage.run_locator), for a classifier sidecar with hand_crop.locator_mirror_average, on a
    frame where that read puts the peak in another cell than the plain read."""
    from training.urgr_train.hand_stage import run_locator
    suffix = "_mirror" if mirror_average else ""
    import cv2
    from training.urgr_train.preprocess import to_tensor
    width, height = 120, 160
    box = (0, 0, width, height)
    for frame_seed in range(seed, seed + 50):
        frame = np.random.default_rng(frame_seed).integers(0, 256, (height, width, 3), dtype=np.uint8)
        frame = cv2.GaussianBlur(frame, (0, 0), 3)  # structure at the nets' scale, not only pixel noise
        crop = crop_person(frame, box, locator.image_size, locator.image_size)
        with torch.no_grad():
            heat, _, features = run_locator(locator, to_tensor(crop)[None], mirror_average)
        top2 = torch.topk(heat[0], 2).values
        # The mirror case wants a frame where the mirror read moves the peak, so that it tells the two apart.
        moved = not mirror_average or int(heat[0].argmax()) != int(run_locator(locator, to_tensor(crop)[None])[0][0].argmax())
        if float(top2[0] - top2[1]) > 1e-3 and moved:
            break
    else:
        raise RuntimeError(f"no frame with a clear heat-map peak for hand_stage_case{suffix}.json")
    cell = int(heat[0].argmax())
    # The crop region of a whole-frame box is the frame (clamped), so the cell centres span the frame.
    centre = heat_peak_point(heat[0], box, locator.grid, TEST_CENTRE_WINDOW)
    rect = hand_rect(centre, height, side_over_box_height)
    hand = crop_hand(frame, rect, classifier.image_size)
    with torch.no_grad():
        logits = classifier(to_tensor(hand)[None], features)[0].double()
    cv2.imwrite(os.path.join(out_dir, f"hand_stage_frame{suffix}.png"), frame)
    doc = {"format": "urgr-hand-stage-case", "version": 1, "frame_png": f"hand_stage_frame{suffix}.png",
           "locator_mirror_average": mirror_average,
           "person_box": list(box), "peak_cell": cell, "centre": list(centre), "hand_rect": list(rect),
           "logits": logits.tolist(), "probabilities": torch.softmax(logits, 0).tolist()}
    with open(os.path.join(out_dir, f"hand_stage_case{suffix}.json"), "w", encoding="utf-8") as f:
        json.dump(doc, f, indent=2)
        f.write("\n")


def hand_models(default_architecture, size):
    """(name, kind, config, model) of the hand locator and the hand classifier, the classifier taking
    the locator's feature count."""
    locator_config = dict(DEFAULT_HAND_LOCATOR) if default_architecture else {**TINY_HAND_LOCATOR, "image_size": size}
    locator = build_hand_locator(**locator_config)
    classifier_config = dict(DEFAULT_HAND_CLASSIFIER) if default_architecture else dict(TINY_HAND_CLASSIFIER)
    classifier_config["features"] = locator.feature_size
    return [("hand_locator", "hand_locator", locator_config, locator),
            ("hand_classifier", "hand_classifier", classifier_config, build_hand_classifier(**classifier_config))]


def make(out_dir, seed, size, default_architecture, fixture_dir=None, hand_stage=True):
    os.makedirs(out_dir, exist_ok=True)
    fixture_dir = fixture_dir or out_dir
    written = []
    description = ("UNTRAINED: random weights (seed %d) from test/tools/make_test_models.py; a valid model "
                   "for tests and plumbing, not a gesture model" % seed)
    for name, kind in (("hqnet", "hqnet"), ("gvit", "classifier")):
        torch.manual_seed(seed)
        if kind == "hqnet":
            config = dict(DEFAULT_HQNET) if default_architecture else {**TINY_HQNET, "image_size": size}
            model = build_hqnet(**config)
        else:
            config = dict(DEFAULT_GVIT) if default_architecture else {**TINY_GVIT, "image_size": size}
            model = build_classifier("gvit", **config)
        model = randomise(model.eval(), seed)
        sharpen_attention(model, ATTENTION_GAIN)
        onnx_path = os.path.join(out_dir, f"{name}.onnx")
        report = export_and_verify(model, kind, name, onnx_path, config["image_size"], fixture_dir=fixture_dir)
        sidecar = build_sidecar(name, f"{name}.onnx", onnx_path, kind, config["image_size"], config,
                                training={"description": description, "seed": seed},
                                provenance={"exported_by": "test/tools/make_test_models.py",
                                            "opencv_max_abs_diff": report["opencv_max_abs_diff"],
                                            "attention_uniformity": report["attention_uniformity"],
                                            "attention_scale_sensitivity": report["attention_scale_sensitivity"]})
        write_sidecar(os.path.join(out_dir, f"{name}.json"), sidecar)
        written.append(onnx_path)
    if not default_architecture:
        # A classifier read with its mirror image (sidecar output.mirror_average): the mean of two
        # forward passes in urgr::GestureClassifier.
        torch.manual_seed(seed)
        config = {**TINY_CNN, "image_size": size}
        model = randomise(build_classifier("cnn", **config).eval(), seed)
        onnx_path = os.path.join(out_dir, "cnn_mirror.onnx")
        report = export_and_verify(model, "classifier", "cnn_mirror", onnx_path, size)
        write_sidecar(os.path.join(out_dir, "cnn_mirror.json"),
                      build_sidecar("cnn", "cnn_mirror.onnx", onnx_path, "classifier", size, config,
                                    training={"description": description, "seed": seed}, mirror_average=True,
                                    provenance={"exported_by": "test/tools/make_test_models.py",
                                                "opencv_max_abs_diff": report["opencv_max_abs_diff"]}))
        written.append(onnx_path)
    if hand_stage:
        written += make_hand_stage(out_dir, fixture_dir, seed, size, default_architecture, description)
    return written


def make_hand_stage(out_dir, fixture_dir, seed, size, default_architecture, description):
    torch.manual_seed(seed)
    written, models = [], {}
    for name, kind, config, model in hand_models(default_architecture, size):
        model = randomise(model.eval(), seed)
        models[kind] = model
        onnx_path = os.path.join(out_dir, f"{name}.onnx")
        report = export_and_verify(model, kind, name, onnx_path, config["image_size"], fixture_dir=fixture_dir)
        sidecar = build_sidecar(name, f"{name}.onnx", onnx_path, kind, config["image_size"], config,
                                training={"description": description, "seed": seed},
                                provenance={"exported_by": "test/tools/make_test_models.py",
                                            "opencv_max_abs_diff": report["opencv_max_abs_diff"]},
                                grid=getattr(model, "grid", None), feature_size=model.feature_size,
                                side_over_box_height=DEFAULT_HAND_SIDE, centre_window_radius=TEST_CENTRE_WINDOW,
                                # the classifier records the locator it goes with, as export_onnx.py writes it
                                locator_probe=locator_probe(models["hand_locator"]) if kind == "hand_classifier" else None)
        write_sidecar(os.path.join(out_dir, f"{name}.json"), sidecar)
        written.append(onnx_path)
        features = model.feature_size
    if not default_architecture:
        # A hand classifier from "another training run": it takes 4 more features than the locator
        # gives, which the runtime must refuse at start-up.
        config = {**TINY_HAND_CLASSIFIER, "features": features + 4}
        model = randomise(build_hand_classifier(**config).eval(), seed)
        onnx_path = os.path.join(out_dir, "hand_classifier_other_features.onnx")
        export_and_verify(model, "hand_classifier", "hand_classifier_other_features", onnx_path, config["image_size"])
        write_sidecar(os.path.join(out_dir, "hand_classifier_other_features.json"),
                      build_sidecar("hand_classifier", os.path.basename(onnx_path), onnx_path, "hand_classifier",
                                    config["image_size"], config, training={"description": description, "seed": seed},
                                    feature_size=model.feature_size, side_over_box_height=DEFAULT_HAND_SIDE))
        written.append(onnx_path)
        # A locator of max_batch 1 (its sidecar says so): the mirror read runs it twice.
        torch.manual_seed(seed)
        config = dict(TINY_GVIT_HAND_LOCATOR, image_size=size)
        model = randomise(build_hand_locator(**config).eval(), seed)
        sharpen_attention(model, ATTENTION_GAIN)
        onnx_path = os.path.join(out_dir, "hand_locator_gvit.onnx")
        report = export_and_verify(model, "hand_locator", "hand_locator_gvit", onnx_path, size)
        write_sidecar(os.path.join(out_dir, "hand_locator_gvit.json"),
                      build_sidecar("hand_locator", os.path.basename(onnx_path), onnx_path, "hand_locator", size, config,
                                    training={"description": description, "seed": seed}, grid=model.grid,
                                    feature_size=model.feature_size, max_batch=model.max_batch,
                                    provenance={"exported_by": "test/tools/make_test_models.py",
                                                "opencv_max_abs_diff": report["opencv_max_abs_diff"]}))
        written.append(onnx_path)
    write_hand_crop_cases(out_dir, seed)
    write_hand_stage_case(out_dir, models["hand_locator"], models["hand_classifier"], DEFAULT_HAND_SIDE, seed)
    write_hand_stage_case(out_dir, models["hand_locator"], models["hand_classifier"], DEFAULT_HAND_SIDE, seed,
                          mirror_average=True)
    return written


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out_dir")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--size", type=int, default=32, help="input size of the tiny models (multiple of 8)")
    parser.add_argument("--default-architecture", action="store_true",
                        help="the training defaults (input size and widths of the shipped models) instead of tiny ones")
    parser.add_argument("--fixture-dir", help="where the parity fixtures go (default: OUT_DIR)")
    parser.add_argument("--no-hand-stage", action="store_true",
                        help="only HQ-Net and GViT (e.g. the placeholder models/, which has no hand stage)")
    args = parser.parse_args()
    if args.size % 8:
        parser.error("--size must be a multiple of 8")
    torch.set_num_threads(2)
    started = time.time()
    try:
        paths = make(args.out_dir, args.seed, args.size, args.default_architecture, args.fixture_dir,
                     hand_stage=not args.no_hand_stage)
    except RuntimeError as err:
        raise SystemExit(f"make_test_models: {err}")
    print(f"wrote {', '.join(paths)} in {time.time() - started:.1f} s")


if __name__ == "__main__":
    main()
