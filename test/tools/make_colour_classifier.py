#!/usr/bin/python3
"""A gesture "classifier" whose answer the tests know: it looks only at the mean colour of its input
and returns the gesture whose prototype colour is nearest. A frame filled with COLOURS[g] is always
classified as g, whatever its size, so a test can make the recognizer right or wrong on purpose.

  /usr/bin/python3 test/tools/make_colour_classifier.py OUT_DIR    -> OUT_DIR/colour_classifier.{onnx,json}

The output order is deliberately not the gesture id order, so the runtime's mapping by the
sidecar's class names is exercised too."""
import hashlib
import json
import os
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

# Prototype colours, RGB in 0..1: at least 1 logit apart for every solid colour below.
COLOURS = {
    "none": (0, 0, 0),
    "pointing": (1, 0, 0),
    "thumbs_down": (0, 1, 0),
    "thumbs_up": (0, 0, 1),
    "stop": (1, 1, 1),
    "beckoning": (1, 1, 0),
}
OUTPUT_ORDER = ["stop", "none", "pointing", "thumbs_down", "thumbs_up", "beckoning"]
SIZE = 32


def bgr255(gesture):
    """The solid BGR 0..255 colour that the classifier reads as `gesture`."""
    r, g, b = COLOURS[gesture]
    return (255 * b, 255 * g, 255 * r)


def build(out_dir):
    # Nearest prototype: argmin |m - c|^2 = argmax (2 m.c - |c|^2), linear in the mean colour m.
    prototypes = np.array([COLOURS[name] for name in OUTPUT_ORDER], dtype=np.float32)  # 6 x 3
    weight = (2 * prototypes).T.astype(np.float32)  # 3 x 6
    bias = -(prototypes ** 2).sum(axis=1).astype(np.float32)
    graph = helper.make_graph(
        [helper.make_node("ReduceMean", ["input"], ["mean"], axes=[2, 3], keepdims=0),
         helper.make_node("MatMul", ["mean", "weight"], ["scores"]),
         helper.make_node("Add", ["scores", "bias"], ["logits"])],
        "colour_classifier",
        [helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, SIZE, SIZE])],
        [helper.make_tensor_value_info("logits", TensorProto.FLOAT, [1, len(OUTPUT_ORDER)])],
        [numpy_helper.from_array(weight, "weight"), numpy_helper.from_array(bias, "bias")])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 11)], producer_name="urgr-tests")
    onnx.checker.check_model(model)
    os.makedirs(out_dir, exist_ok=True)
    onnx_path = os.path.join(out_dir, "colour_classifier.onnx")
    onnx.save(model, onnx_path)
    with open(onnx_path, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()
    sidecar = {
        "format": "urgr-model-sidecar", "version": 1, "model": "colour_classifier_test_double",
        "onnx": "colour_classifier.onnx", "onnx_sha256": digest,
        "input": {"name": "input", "width": SIZE, "height": SIZE, "channels": 3, "color_order": "RGB",
                  "layout": "NCHW", "scale": 1.0 / 255.0, "mean": [0, 0, 0], "std": [1, 1, 1], "resize": "stretch"},
        "output": {"names": ["logits"], "kind": "class_logits"},
        "classes": OUTPUT_ORDER,
        "crop": {"rule": "diag_over_a", "a": 6.5},
        "provenance": {"made_by": "test/tools/make_colour_classifier.py", "purpose": "test double, never shipped"},
    }
    with open(os.path.join(out_dir, "colour_classifier.json"), "w", encoding="utf-8") as f:
        json.dump(sidecar, f, indent=2)
    return onnx_path


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    print(build(sys.argv[1]))
