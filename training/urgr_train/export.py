"""ONNX export of HQ-Net and the classifiers for OpenCV 4.6 DNN, its verification against PyTorch,
the attention-uniformity check, and the JSON sidecar."""
import math
import warnings

import numpy as np
import torch

from . import GESTURES
from .onnx_tools import opencv_forward, postprocess, sha256_of

HQNET_INPUTS = ("input", "edges")
HQNET_OUTPUT = "restored"
CLASSIFIER_INPUT = "input"
CLASSIFIER_OUTPUT = "logits"
OPSET = 11


def dummy_inputs(kind, size, seed=0):
    generator = torch.Generator().manual_seed(seed)
    image = torch.rand(1, 3, size, size, generator=generator) * 2.0 - 1.0
    if kind == "hqnet":
        edges = (torch.rand(1, 1, size, size, generator=generator) > 0.85).float()
        return (image, edges)
    return (image,)


def export_model(model, kind, size, path, inputs=None):
    """Exports `model` (eval mode) at a static batch-1 size; kind is 'hqnet' or 'classifier'.
    Post-processes the graph for OpenCV (see onnx_tools.postprocess)."""
    model.eval()
    inputs = inputs if inputs is not None else dummy_inputs(kind, size)
    input_names = list(HQNET_INPUTS) if kind == "hqnet" else [CLASSIFIER_INPUT]
    output_names = [HQNET_OUTPUT] if kind == "hqnet" else [CLASSIFIER_OUTPUT]
    with warnings.catch_warnings():
        # The class token's batch is read as a Python int on purpose (a constant 1 in the graph).
        warnings.filterwarnings("ignore", category=torch.jit.TracerWarning)
        torch.onnx.export(model, tuple(inputs), str(path), input_names=input_names,
                          output_names=output_names, opset_version=OPSET, do_constant_folding=True)
    return postprocess(str(path))


def torch_forward(model, inputs):
    with torch.no_grad():
        return model(*inputs).numpy()


def compare_with_opencv(model, kind, path, inputs):
    """Max abs difference between PyTorch and cv2.dnn outputs of the ONNX at `path`."""
    expected = torch_forward(model, inputs)
    names = HQNET_INPUTS if kind == "hqnet" else (CLASSIFIER_INPUT,)
    got = opencv_forward(path, {n: t.numpy() for n, t in zip(names, inputs)})[0]
    if got.shape != expected.shape:
        raise RuntimeError(f"{path}: OpenCV output shape {got.shape} != PyTorch {expected.shape}")
    return float(np.abs(got - expected).max()), expected


def attention_uniformity(model, inputs):
    """Mean normalised entropy H/log(N) of the attention rows of every attention module (1.0 =
    uniform). Parity checks on near-uniform attention cannot see a dropped scale factor."""
    modules = model.attention_modules() if hasattr(model, "attention_modules") else []
    if not modules:
        return None
    for m in modules:
        m.record = True
    try:
        torch_forward(model, inputs)
        values = []
        for m in modules:
            attn = m.last_attention.clamp_min(1e-12)
            entropy = -(attn * attn.log()).sum(-1) / math.log(attn.shape[-1])
            values.append(float(entropy.mean()))
    finally:
        for m in modules:
            m.record = False
            m.last_attention = None
    return {"per_module": [round(v, 4) for v in values], "max": round(max(values), 4)}


def sharpen_attention(model, gain):
    """Scales the q and k projections by sqrt(gain) each, so attention logits grow by `gain`: used on
    untrained (test) models, whose attention is near-uniform, to make parity tests meaningful."""
    root = math.sqrt(gain)
    with torch.no_grad():
        for m in model.attention_modules():
            d = m.dim
            m.qkv.weight[: 2 * d] *= root
            m.qkv.bias[: 2 * d] *= root


def build_sidecar(model_name, onnx_file, onnx_path, kind, size, config, training=None, metrics=None,
                  provenance=None, crop_a=6.5, canny=None):
    """The urgr-model-sidecar (version 1) for an exported model; see training/README.md."""
    normalisation = {"color_order": "BGR", "layout": "NCHW", "scale": 1.0 / 255.0,
                     "mean": [0.5, 0.5, 0.5], "std": [0.5, 0.5, 0.5]}
    sidecar = {
        "format": "urgr-model-sidecar", "version": 1, "model": model_name,
        "onnx": onnx_file, "onnx_sha256": sha256_of(onnx_path),
        "input": {"name": CLASSIFIER_INPUT if kind != "hqnet" else HQNET_INPUTS[0], "width": size,
                  "height": size, "channels": 3, **normalisation, "resize": "stretch",
                  "interpolation": "area_if_shrinking_both_else_linear"},
        "crop": {"rule": "diag_over_a", "a": crop_a, "rounding": "outward (floor origin, ceil end), clamped"},
        "architecture": config,
    }
    if kind == "hqnet":
        sidecar["output"] = {"names": [HQNET_OUTPUT], "kind": "image", "width": size, "height": size,
                             "channels": 3, **normalisation,
                             "to_pixels": "pixel = clamp(round((y * std + mean) / scale), 0, 255)"}
        sidecar["preprocess"] = {"canny": canny}
    else:
        sidecar["output"] = {"names": [CLASSIFIER_OUTPUT], "kind": "class_logits", "softmax": "outside the graph"}
        sidecar["classes"] = list(GESTURES)
    sidecar["training"] = training or {}
    sidecar["metrics"] = metrics or {}
    sidecar["provenance"] = provenance or {}
    return sidecar
