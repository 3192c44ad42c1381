#!/usr/bin/python3
"""Make small, randomly initialised (seeded) but valid HQ-Net and GViT ONNX models with sidecars
and parity fixtures, for C++ tests that need "a model", not a trained one. Every model is verified
in cv2.dnn against PyTorch (max abs diff <= 1e-4) before it is written, and its attention is
sharpened so that the parity fixtures would reveal a dropped attention scale.

  /usr/bin/python3 test/tools/make_test_models.py OUT_DIR [--seed 0] [--size 32]
  /usr/bin/python3 test/tools/make_test_models.py OUT_DIR --default-architecture   # shipped sizes/widths
  /usr/bin/python3 test/tools/make_test_models.py models --default-architecture --fixture-dir test/fixtures/nets
      (the untrained placeholder in models/ until issue 5 trains the real ones)
Writes OUT_DIR/{hqnet,gvit}.onnx + .json and OUT_DIR/{hqnet,gvit}_parity.* (see training/README.md).
"""
import argparse
import os
import sys
import time

import torch

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "training"))
from urgr_train.export import build_sidecar, export_and_verify, sharpen_attention, write_sidecar  # noqa: E402
from urgr_train.models import DEFAULT_GVIT, DEFAULT_HQNET, build_classifier, build_hqnet  # noqa: E402

TINY_GVIT = {"gcn_channels": [4, 8], "patch": 8, "dim": 16, "depth": 1, "heads": 2, "mlp_ratio": 2.0,
             "dropout": 0.0, "vit_dropout": 0.0, "pool": "cls"}
TINY_HQNET = {"width": 4, "edge_width": 4, "latent": [4, 8, 8], "attn_heads": 2, "dropout": 0.0}
ATTENTION_GAIN = 64.0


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


def make(out_dir, seed, size, default_architecture, fixture_dir=None):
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
    return written


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out_dir")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--size", type=int, default=32, help="input size of the tiny models (multiple of 8)")
    parser.add_argument("--default-architecture", action="store_true",
                        help="the training defaults (input size and widths of the shipped models) instead of tiny ones")
    parser.add_argument("--fixture-dir", help="where the parity fixtures go (default: OUT_DIR)")
    args = parser.parse_args()
    if args.size % 8:
        parser.error("--size must be a multiple of 8")
    torch.set_num_threads(2)
    started = time.time()
    try:
        paths = make(args.out_dir, args.seed, args.size, args.default_architecture, args.fixture_dir)
    except RuntimeError as err:
        raise SystemExit(f"make_test_models: {err}")
    print(f"wrote {', '.join(paths)} in {time.time() - started:.1f} s")


if __name__ == "__main__":
    main()
