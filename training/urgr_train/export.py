"""ONNX export of HQ-Net and the classifiers for OpenCV 4.6 DNN, its verification against PyTorch,
the attention-uniformity check, and the JSON sidecar."""
import json
import math
import os
import warnings

import numpy as np
import torch

from . import GESTURES
from .models import HQNet, HQNetWithAttention, exported_form
from .onnx_tools import opencv_forward, postprocess, sha256_of

HQNET_INPUTS = ("input", "edges")
HQNET_OUTPUT = "restored"
HQNET_ATTENTION_OUTPUT = "attention"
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


def output_names(kind):
    return [HQNET_OUTPUT, HQNET_ATTENTION_OUTPUT] if kind == "hqnet" else [CLASSIFIER_OUTPUT]


def graph_module(model, kind):
    """The module that is traced: HQ-Net also outputs its attention latent (for parity tests)."""
    # The wrapper takes the model's mode: a fresh Module is in training mode, and torch.onnx.export
    # restores the traced module's mode afterwards, which would flip the BatchNorms into training.
    return HQNetWithAttention(model).train(model.training) if kind == "hqnet" else model


def export_model(model, kind, size, path, inputs=None):
    """Exports `model` (eval mode) at a static batch-1 size; kind is 'hqnet' or 'classifier'.
    Post-processes the graph for OpenCV (see onnx_tools.postprocess)."""
    model.eval()
    inputs = inputs if inputs is not None else dummy_inputs(kind, size)
    input_names = list(HQNET_INPUTS) if kind == "hqnet" else [CLASSIFIER_INPUT]
    with warnings.catch_warnings():
        # The class token's batch is read as a Python int on purpose (a constant 1 in the graph).
        warnings.filterwarnings("ignore", category=torch.jit.TracerWarning)
        torch.onnx.export(graph_module(model, kind), tuple(inputs), str(path), input_names=input_names,
                          output_names=output_names(kind), opset_version=OPSET, do_constant_folding=True)
    return postprocess(str(path))


def torch_forward(model, inputs):
    with torch.no_grad(), exported_form():
        return model(*inputs).numpy()


def graph_outputs(model, kind, inputs):
    """PyTorch values of every graph output, in output_names(kind) order."""
    with torch.no_grad(), exported_form():
        out = graph_module(model, kind)(*inputs)
    return [t.numpy() for t in (out if isinstance(out, tuple) else (out,))]


def compare_with_opencv(model, kind, path, inputs):
    """Max abs difference between PyTorch and cv2.dnn over all outputs of the ONNX at `path`."""
    expected = graph_outputs(model, kind, inputs)
    names = HQNET_INPUTS if kind == "hqnet" else (CLASSIFIER_INPUT,)
    got = opencv_forward(path, {n: t.numpy() for n, t in zip(names, inputs)}, output_names(kind))
    worst = 0.0
    for name, g, e in zip(output_names(kind), got, expected):
        if g.shape != e.shape:
            raise RuntimeError(f"{path}: OpenCV output {name!r} shape {g.shape} != PyTorch {e.shape}")
        worst = max(worst, float(np.abs(g - e).max()))
    return worst, expected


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
                  provenance=None, crop_a=6.5):
    """The urgr-model-sidecar (version 1) for an exported model; see training/README.md."""
    from . import preprocess
    normalisation = {"color_order": preprocess.COLOR_ORDER, "layout": "NCHW", "scale": preprocess.SCALE,
                     "mean": [preprocess.MEAN] * 3, "std": [preprocess.STD] * 3}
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
        sidecar["output"] = {"names": output_names(kind), "kind": "image", "width": size, "height": size,
                             "channels": 3, **normalisation,
                             "to_pixels": "pixel = clamp(round((y * std + mean) / scale), 0, 255)",
                             "diagnostic_outputs": {HQNET_ATTENTION_OUTPUT: "attention-path latent, for parity tests only"}}
        from .preprocess import CANNY
        sidecar["preprocess"] = {"canny": dict(CANNY)}
    else:
        sidecar["output"] = {"names": [CLASSIFIER_OUTPUT], "kind": "class_logits", "softmax": "outside the graph"}
        sidecar["classes"] = list(GESTURES)
    sidecar["training"] = training or {}
    sidecar["metrics"] = metrics or {}
    sidecar["provenance"] = provenance or {}
    return sidecar


def scale_sensitivity(model, inputs):
    """Max abs change of the output when every attention drops its 1/sqrt(d) scale (what OpenCV's
    fusion bug does to a scale applied after q @ k^T). A parity fixture detects that bug only when
    this is well above the parity tolerance."""
    modules = model.attention_modules() if hasattr(model, "attention_modules") else []
    if not modules:
        return None
    kind = "hqnet" if isinstance(model, HQNet) else "classifier"
    reference = graph_outputs(model, kind, inputs)
    saved = [m.scale for m in modules]
    try:
        for m in modules:
            m.scale = 1.0
        changed = graph_outputs(model, kind, inputs)
    finally:
        for m, s in zip(modules, saved):
            m.scale = s
    return max(float(np.abs(c - r).max()) for c, r in zip(changed, reference))


def parity_crop(size, seed=7):
    """A deterministic person-like test crop (BGR uint8): a stick figure with one arm out on a
    textured background, so edges, attention and colours all carry signal."""
    import cv2
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:size, 0:size]
    image = np.stack([60 + 80 * xx / size, 90 + 40 * yy / size, 140 - 60 * xx / size], -1)
    image = np.clip(image + rng.normal(0, 6, image.shape), 0, 255).astype(np.uint8)
    s = size / 96.0
    p = lambda x, y: (int(round(x * s)), int(round(y * s)))  # noqa: E731
    cv2.rectangle(image, p(38, 30), p(58, 66), (40, 60, 170), -1)          # torso
    cv2.circle(image, p(48, 20), max(2, int(8 * s)), (120, 160, 220), -1)  # head
    cv2.line(image, p(40, 66), p(36, 92), (50, 50, 60), max(1, int(5 * s)))
    cv2.line(image, p(56, 66), p(60, 92), (50, 50, 60), max(1, int(5 * s)))
    cv2.line(image, p(56, 36), p(86, 30), (120, 160, 220), max(1, int(4 * s)))  # pointing arm
    cv2.line(image, p(40, 36), p(32, 60), (120, 160, 220), max(1, int(4 * s)))
    return image


def model_inputs_for_crop(kind, crop):
    from .preprocess import canny_edges, to_tensor
    image = to_tensor(crop)[None]
    if kind == "hqnet":
        return (image, torch.from_numpy(canny_edges(crop))[None, None])
    return (image,)


def write_parity_fixture(fixture_dir, name, kind, model, onnx_path, crop, opencv_diff, tolerance,
                         uniformity, sensitivity):
    """<name>_parity.json (+ _input.png, and for HQ-Net _edges.png, _output.f32, _output.png):
    the committed input crop and the PyTorch output the C++ side must reproduce."""
    import cv2
    from .preprocess import canny_edges, to_image
    os.makedirs(fixture_dir, exist_ok=True)
    inputs = model_inputs_for_crop(kind, crop)
    outputs = graph_outputs(model, kind, inputs)
    expected = outputs[0]
    input_png = f"{name}_parity_input.png"
    cv2.imwrite(os.path.join(fixture_dir, input_png), crop)
    doc = {"format": "urgr-parity-fixture", "version": 1, "model": name,
           "onnx_sha256": sha256_of(onnx_path), "input_png": input_png,
           "input_note": "BGR 8-bit crop already at the model input size; normalise as the sidecar says",
           "tolerance_max_abs": tolerance, "opencv_python_max_abs_diff": opencv_diff,
           "attention_uniformity": uniformity, "attention_scale_sensitivity": sensitivity}
    if kind == "hqnet":
        edges = canny_edges(crop)
        edges_png = f"{name}_parity_edges.png"
        cv2.imwrite(os.path.join(fixture_dir, edges_png), (edges * 255).astype(np.uint8))
        raw = f"{name}_parity_output.f32"
        expected.astype("<f4").tofile(os.path.join(fixture_dir, raw))
        attention_raw = f"{name}_parity_attention.f32"
        outputs[1].astype("<f4").tofile(os.path.join(fixture_dir, attention_raw))
        pixels_png = f"{name}_parity_output.png"
        cv2.imwrite(os.path.join(fixture_dir, pixels_png), to_image(torch.from_numpy(expected[0])))
        doc.update(edges_png=edges_png, edges_nonzero=int(edges.sum()),
                   output={"name": HQNET_OUTPUT, "shape": list(expected.shape), "raw_f32_le": raw,
                           "pixels_png": pixels_png,
                           "pixels_note": "the output through the sidecar's to_pixels (what SuperResolver returns)",
                           "stats": {"mean": float(expected.mean()), "std": float(expected.std()),
                                     "min": float(expected.min()), "max": float(expected.max())}},
                   attention={"name": HQNET_ATTENTION_OUTPUT, "shape": list(outputs[1].shape),
                              "raw_f32_le": attention_raw,
                              "note": "second graph output: the attention path's latent, compared so that a "
                                      "wrong attention cannot hide behind the decoder"})
    else:
        logits = expected[0].astype(np.float64)
        probabilities = np.exp(logits - logits.max())
        probabilities /= probabilities.sum()
        doc.update(output={"name": CLASSIFIER_OUTPUT, "logits": [float(v) for v in logits],
                           "probabilities": [float(v) for v in probabilities],
                           "argmax": int(logits.argmax()), "class": GESTURES[int(logits.argmax())]})
    path = os.path.join(fixture_dir, f"{name}_parity.json")
    with open(path, "w", encoding="utf-8") as f:
        json.dump(doc, f, indent=2)
        f.write("\n")
    return path


def export_and_verify(model, kind, name, onnx_path, size, tolerance=1e-4, min_sensitivity_factor=10.0,
                      allow_uniform=False, fixture_dir=None, crop=None, log=print):
    """Exports, verifies in cv2.dnn (random input and the parity crop, max abs diff <= tolerance),
    checks that the parity crop's attention would reveal a dropped attention scale, writes the
    parity fixture. Near-uniform attention is judged by its effect, not by entropy alone: the output
    must move by >= min_sensitivity_factor * tolerance when the scale is dropped (the entropy is
    printed and recorded too). Returns a report dict; raises RuntimeError when a check fails."""
    model.eval()
    graph_fixes = export_model(model, kind, size, onnx_path)
    crop = crop if crop is not None else parity_crop(size)
    crop_inputs = model_inputs_for_crop(kind, crop)
    diffs = [compare_with_opencv(model, kind, onnx_path, inputs)[0]
             for inputs in (dummy_inputs(kind, size), crop_inputs)]
    diff = max(diffs)
    log(f"{name}: OpenCV vs PyTorch max abs diff {diff:.3g} (tolerance {tolerance:g})")
    if not diff <= tolerance:
        raise RuntimeError(f"{onnx_path}: OpenCV output differs from PyTorch by {diff:.3g} > {tolerance:g}")
    uniformity = attention_uniformity(model, crop_inputs)
    sensitivity = scale_sensitivity(model, crop_inputs)
    if uniformity is not None:
        needed = min_sensitivity_factor * tolerance
        log(f"{name}: attention normalised entropy per module {uniformity['per_module']} (1 = uniform); "
            f"dropping the attention scale changes the output by {sensitivity:.3g} (needed >= {needed:g})")
        if sensitivity < needed and not allow_uniform:
            raise RuntimeError(
                f"{name}: attention on the parity crop is too uniform: dropping its scale changes the output "
                f"by only {sensitivity:.3g} < {needed:g}, so a parity test could not see OpenCV's dropped-scale "
                f"bug. Train longer, pass another --fixture-image, or --allow-uniform-attention")
    fixture = None
    if fixture_dir:
        fixture = write_parity_fixture(fixture_dir, name, kind, model, onnx_path, crop, diff, tolerance,
                                       uniformity, sensitivity)
        log(f"{name}: parity fixture {fixture}")
    return {"graph_fixes": graph_fixes, "opencv_max_abs_diff": diff, "attention_uniformity": uniformity,
            "attention_scale_sensitivity": sensitivity, "fixture": fixture}


def write_sidecar(path, sidecar):
    with open(path, "w", encoding="utf-8") as f:
        json.dump(sidecar, f, indent=2)
        f.write("\n")
