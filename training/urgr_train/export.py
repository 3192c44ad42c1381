"""ONNX export of HQ-Net, the classifiers and the hand stage's two nets for OpenCV 4.6 DNN, its
verification against PyTorch, the attention-uniformity check, and the JSON sidecar.
Kinds: "hqnet", "classifier" (GViT and the baselines), "hand_locator", "hand_classifier"."""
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
HAND_LOCATOR_OUTPUTS = ("heatmap", "logits", "features")
HAND_CLASSIFIER_INPUTS = ("hand", "person_features")
HAND_CROP_RULE = "square_side_over_box_height"
OPSET = 11


def dummy_inputs(kind, size, seed=0, feature_size=None):
    """Random graph inputs; the hand classifier's person_features are non-negative, as the locator's
    (a mean of ReLU outputs) are."""
    generator = torch.Generator().manual_seed(seed)
    image = torch.rand(1, 3, size, size, generator=generator) * 2.0 - 1.0
    if kind == "hqnet":
        edges = (torch.rand(1, 1, size, size, generator=generator) > 0.85).float()
        return (image, edges)
    if kind == "hand_classifier":
        return (image, torch.rand(1, feature_size, generator=generator) * 2.0)
    return (image,)


def input_names(kind):
    return {"hqnet": list(HQNET_INPUTS), "hand_classifier": list(HAND_CLASSIFIER_INPUTS)}.get(kind, [CLASSIFIER_INPUT])


def output_names(kind):
    return {"hqnet": [HQNET_OUTPUT, HQNET_ATTENTION_OUTPUT],
            "hand_locator": list(HAND_LOCATOR_OUTPUTS)}.get(kind, [CLASSIFIER_OUTPUT])


def graph_module(model, kind):
    """The module that is traced: HQ-Net also outputs its attention latent (for parity tests)."""
    # The wrapper takes the model's mode: a fresh Module is in training mode, and torch.onnx.export
    # restores the traced module's mode afterwards, which would flip the BatchNorms into training.
    return HQNetWithAttention(model).train(model.training) if kind == "hqnet" else model


def export_model(model, kind, size, path, inputs=None):
    """Exports `model` (eval mode) at a static batch-1 size; kind is one of the module docstring's.
    Post-processes the graph for OpenCV (see onnx_tools.postprocess)."""
    model.eval()
    inputs = inputs if inputs is not None else dummy_inputs(kind, size, feature_size=getattr(model, "feature_size", None))
    with warnings.catch_warnings():
        # The class token's batch is read as a Python int on purpose (a constant 1 in the graph).
        warnings.filterwarnings("ignore", category=torch.jit.TracerWarning)
        torch.onnx.export(graph_module(model, kind), tuple(inputs), str(path), input_names=input_names(kind),
                          output_names=output_names(kind), opset_version=OPSET, do_constant_folding=True)
    return postprocess(str(path))


def torch_forward(model, inputs):
    with torch.no_grad(), exported_form():
        out = model(*inputs)
    return tuple(o.numpy() for o in out) if isinstance(out, tuple) else out.numpy()


def graph_outputs(model, kind, inputs):
    """PyTorch values of every graph output, in output_names(kind) order."""
    with torch.no_grad(), exported_form():
        out = graph_module(model, kind)(*inputs)
    return [t.numpy() for t in (out if isinstance(out, tuple) else (out,))]


def compare_with_opencv(model, kind, path, inputs):
    """Max abs difference between PyTorch and cv2.dnn over all outputs of the ONNX at `path`."""
    expected = graph_outputs(model, kind, inputs)
    got = opencv_forward(path, {n: t.numpy() for n, t in zip(input_names(kind), inputs)}, output_names(kind))
    worst = 0.0
    for name, g, e in zip(output_names(kind), got, expected):
        if g.shape != e.shape:
            raise RuntimeError(f"{path}: OpenCV output {name!r} shape {g.shape} != PyTorch {e.shape}")
        worst = max(worst, float(np.abs(g - e).max()))
    return worst, expected


def mirror_batch_difference(model, path, crop_inputs):
    """The hand locator is run on a batch of two at run time (the crop and its mirror image,
    urgr::HandLocator::locate): max abs difference between PyTorch and cv2.dnn on such a batch, each
    output compared per sample (OpenCV 4.6 may add a unit axis: ReduceMean of a batch of two gives
    [2, 1, C]). A graph that runs at batch 1 can still fail or differ here (a Concat on axis 1 after
    that ReduceMean does)."""
    import cv2
    image = crop_inputs[0]
    batch = torch.cat([image, torch.flip(image, [3])])
    expected = graph_outputs(model, "hand_locator", (batch,))
    try:
        got = opencv_forward(path, {input_names("hand_locator")[0]: batch.numpy()}, output_names("hand_locator"))
    except cv2.error as err:
        raise RuntimeError(f"{path}: OpenCV cannot run a batch of two (the runtime's mirror read): {err}") from None
    worst = 0.0
    for name, g, e in zip(output_names("hand_locator"), got, expected):
        if g.size != e.size:
            raise RuntimeError(f"{path}: OpenCV output {name!r} for a batch of two has shape {g.shape}, PyTorch {e.shape}")
        worst = max(worst, float(np.abs(g.reshape(e.shape) - e).max()))
    return worst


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


def hand_crop_block(side_over_box_height, window_radius=0, mirror_average=False):
    """The hand classifier sidecar's "hand_crop": how the runtime cuts its input (crop.hand_rect /
    crop.crop_hand; the C++ core's urgr::handRegion / urgr::cropHand) around the located centre
    (hand_dataset.centre_rule; urgr::heatPeakPoint), and whether the locator is read on the person
    crop alone or as the mean of the crop and its mirror image (hand_stage.run_locator), heat map and
    features alike: the classifier's fusion weight was chosen under that reading."""
    from .hand_dataset import centre_rule
    if not (isinstance(side_over_box_height, (int, float)) and 0 < side_over_box_height <= 10):
        raise ValueError(f"hand crop: side_over_box_height must be a number in (0, 10], got {side_over_box_height!r}")
    return {"rule": HAND_CROP_RULE, "side_over_box_height": float(side_over_box_height),
            **centre_rule(window_radius), "border": "replicate", "locator_mirror_average": bool(mirror_average),
            "rounding": "side = max(1, floor(k * box_height + 0.5)); x0 = floor(cx - side / 2 + 0.5), y0 likewise",
            "source": "the full-resolution frame, not the person crop; resized by the input block's interpolation"}


def build_sidecar(model_name, onnx_file, onnx_path, kind, size, config, training=None, metrics=None,
                  provenance=None, crop_a=6.5, grid=None, feature_size=None, side_over_box_height=None,
                  centre_window_radius=0, locator_mirror_average=False, locator_probe=None, mirror_average=False,
                  max_batch=0):
    """The urgr-model-sidecar (version 1) for an exported model; see training/README.md. A classifier
    with `mirror_average` is read as the mean of its outputs for the crop and its mirror image (the
    runtime's urgr::GestureClassifier runs the two one after the other). The hand
    locator needs `grid` and `feature_size`, the hand classifier `feature_size` and
    `side_over_box_height` (and `centre_window_radius`, 0 = the arg-max cell; `locator_probe`,
    hand_stage.locator_probe of the locator it was fused for: the runtime then refuses another)."""
    from . import preprocess
    normalisation = {"color_order": preprocess.COLOR_ORDER, "layout": "NCHW", "scale": preprocess.SCALE,
                     "mean": [preprocess.MEAN] * 3, "std": [preprocess.STD] * 3}
    sidecar = {
        "format": "urgr-model-sidecar", "version": 1, "model": model_name,
        "onnx": onnx_file, "onnx_sha256": sha256_of(onnx_path),
        "input": {"name": input_names(kind)[0], "width": size,
                  "height": size, "channels": 3, **normalisation, "resize": "stretch",
                  "interpolation": "area_if_shrinking_both_else_linear"},
        "crop": {"rule": "diag_over_a", "a": crop_a, "rounding": "outward (floor origin, ceil end), clamped"},
        "architecture": config,
    }
    if max_batch:  # the model's max_batch (1: OpenCV 4.6 cannot batch its transformer; two passes to mirror)
        sidecar["input"]["max_batch"] = max_batch
    if kind in ("hand_locator", "hand_classifier") and not (isinstance(feature_size, int) and feature_size > 0):
        raise ValueError(f"{model_name}: a {kind} sidecar needs the feature size, got {feature_size!r}")
    if kind == "hand_locator":
        if not (isinstance(grid, int) and grid > 0):
            raise ValueError(f"{model_name}: a hand_locator sidecar needs the grid size, got {grid!r}")
        sidecar["output"] = {"names": output_names(kind), "kind": "hand_heatmap", "grid": grid, "features": feature_size,
                             "heatmap": "G*G logits, row-major (row = y) over the crop region; cell (i, j) stands for "
                                        "(x0 + (j + 0.5) / G * w, y0 + (i + 0.5) / G * h); the hand = the first maximum, "
                                        "its point by the hand classifier sidecar's hand_crop.centre rule",
                             "diagnostic_outputs": {"logits": "the gesture guessed from the person crop alone"},
                             "softmax": "outside the graph"}
        sidecar["classes"] = list(GESTURES)
    elif kind == "hand_classifier":
        # No "crop" block: this net never sees the person crop (the locator's sidecar has the crop rule).
        del sidecar["crop"]
        sidecar["hand_crop"] = hand_crop_block(side_over_box_height, centre_window_radius, locator_mirror_average)
        sidecar["inputs"] = {"person_features": {"name": HAND_CLASSIFIER_INPUTS[1], "size": feature_size,
                                                 "source": "the hand locator's features output, unchanged"}}
        if locator_probe is not None:
            if len(locator_probe.get("features", [])) != feature_size:
                raise ValueError(f"{model_name}: the locator probe has {len(locator_probe.get('features', []))} "
                                 f"features, the classifier takes {feature_size}")
            sidecar["inputs"]["person_features"]["locator_probe"] = locator_probe
        sidecar["output"] = {"names": [CLASSIFIER_OUTPUT], "kind": "class_logits", "softmax": "outside the graph"}
        sidecar["classes"] = list(GESTURES)
    elif kind == "hqnet":
        sidecar["output"] = {"names": output_names(kind), "kind": "image", "width": size, "height": size,
                             "channels": 3, **normalisation,
                             "to_pixels": "pixel = clamp(round((y * std + mean) / scale), 0, 255)",
                             "diagnostic_outputs": {HQNET_ATTENTION_OUTPUT: "attention-path latent, for parity tests only"}}
        from .preprocess import CANNY
        sidecar["preprocess"] = {"canny": dict(CANNY)}
    else:
        sidecar["output"] = {"names": [CLASSIFIER_OUTPUT], "kind": "class_logits", "softmax": "outside the graph",
                             "mirror_average": bool(mirror_average)}
        if mirror_average:
            sidecar["output"]["mirror_rule"] = ("the logits of the input blob and of its left-right mirror (each plane "
                                                "flipped after the resize), averaged, then the softmax")
        sidecar["classes"] = list(GESTURES)
    sidecar["training"] = training or {}
    sidecar["metrics"] = metrics or {}
    sidecar["provenance"] = provenance or {}
    return sidecar


def scale_sensitivity(model, inputs, kind=None):
    """Max abs change of the output when every attention drops its 1/sqrt(d) scale (what OpenCV's
    fusion bug does to a scale applied after q @ k^T). A parity fixture detects that bug only when
    this is well above the parity tolerance."""
    modules = model.attention_modules() if hasattr(model, "attention_modules") else []
    if not modules:
        return None
    kind = kind or ("hqnet" if isinstance(model, HQNet) else "classifier")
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


def parity_hand_crop(size, seed=11):
    """A deterministic hand-like test crop (BGR uint8): a fist with a raised thumb on a textured
    background, for the hand classifier's parity fixture."""
    import cv2
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:size, 0:size]
    image = np.stack([110 + 50 * yy / size, 70 + 60 * xx / size, 90 + 30 * (xx + yy) / (2 * size)], -1)
    image = np.clip(image + rng.normal(0, 8, image.shape), 0, 255).astype(np.uint8)
    s = size / 64.0
    p = lambda x, y: (int(round(x * s)), int(round(y * s)))  # noqa: E731
    skin = (110, 150, 210)
    cv2.line(image, p(32, 63), p(32, 44), (60, 60, 150), max(1, int(10 * s)))   # sleeve / forearm
    cv2.ellipse(image, p(32, 36), (max(2, int(11 * s)), max(2, int(9 * s))), 0, 0, 360, skin, -1)  # fist
    cv2.line(image, p(38, 30), p(41, 16), skin, max(1, int(5 * s)))               # thumb up
    for k in range(3):
        cv2.line(image, p(24, 31 + 4 * k), p(36, 31 + 4 * k), (80, 110, 170), 1)  # finger folds
    return image


def parity_features(feature_size, seed=13):
    """A deterministic stand-in for the locator's features (non-negative, as theirs) for the hand
    classifier's parity fixture, which is exported on its own."""
    return torch.rand(1, feature_size, generator=torch.Generator().manual_seed(seed)) * 2.0


def model_inputs_for_crop(kind, crop, features=None):
    """The graph inputs for a BGR crop (and, for the hand classifier, its person_features [1, F])."""
    from .preprocess import canny_edges, to_tensor
    image = to_tensor(crop)[None]
    if kind == "hqnet":
        return (image, torch.from_numpy(canny_edges(crop))[None, None])
    if kind == "hand_classifier":
        if features is None:
            raise ValueError("the hand classifier's inputs need person_features")
        return (image, features)
    return (image,)


def logits_record(logits):
    logits = np.asarray(logits, np.float64).reshape(-1)
    probabilities = np.exp(logits - logits.max())
    probabilities /= probabilities.sum()
    return {"logits": [float(v) for v in logits], "probabilities": [float(v) for v in probabilities],
            "argmax": int(logits.argmax()), "class": GESTURES[int(logits.argmax())]}


def write_parity_fixture(fixture_dir, name, kind, model, onnx_path, crop, opencv_diff, tolerance,
                         uniformity, sensitivity, features=None):
    """<name>_parity.json (+ _input.png, and for HQ-Net _edges.png, _output.f32, _output.png):
    the committed input crop and the PyTorch output the C++ side must reproduce. The hand
    classifier's fixture also holds the person_features it was given."""
    import cv2
    from .preprocess import canny_edges, to_image
    os.makedirs(fixture_dir, exist_ok=True)
    inputs = model_inputs_for_crop(kind, crop, features)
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
    elif kind == "hand_locator":
        heatmap, logits, feats = (o.reshape(-1).astype(np.float64) for o in outputs)
        peak = np.exp(heatmap - heatmap.max())
        doc.update(grid=int(model.grid), output={
            "heatmap": [float(v) for v in heatmap], "peak_cell": int(heatmap.argmax()),
            "peak_probability": float(peak.max() / peak.sum()),
            "logits": logits_record(logits), "features": [float(v) for v in feats]})
    elif kind == "hand_classifier":
        doc.update(person_features=[float(v) for v in inputs[1].reshape(-1)],
                   output={"name": CLASSIFIER_OUTPUT, **logits_record(expected[0])})
    else:
        doc.update(output={"name": CLASSIFIER_OUTPUT, **logits_record(expected[0])})
    path = os.path.join(fixture_dir, f"{name}_parity.json")
    with open(path, "w", encoding="utf-8") as f:
        json.dump(doc, f, indent=2)
        f.write("\n")
    return path


def default_parity_crop(kind, size):
    return parity_hand_crop(size) if kind == "hand_classifier" else parity_crop(size)


def export_and_verify(model, kind, name, onnx_path, size, tolerance=1e-4, min_sensitivity_factor=10.0,
                      allow_uniform=False, fixture_dir=None, crop=None, features=None, log=print):
    """Exports, verifies in cv2.dnn (random input and the parity crop, max abs diff <= tolerance),
    checks that the parity crop's attention would reveal a dropped attention scale, writes the
    parity fixture. Near-uniform attention is judged by its effect, not by entropy alone: the output
    must move by >= min_sensitivity_factor * tolerance when the scale is dropped (the entropy is
    printed and recorded too). The hand classifier's parity input also takes `features` ([1, F];
    default parity_features). Returns a report dict; raises RuntimeError when a check fails."""
    model.eval()
    graph_fixes = export_model(model, kind, size, onnx_path)
    crop = crop if crop is not None else default_parity_crop(kind, size)
    feature_size = getattr(model, "feature_size", None)
    if kind == "hand_classifier" and features is None:
        features = parity_features(feature_size)
    crop_inputs = model_inputs_for_crop(kind, crop, features)
    diffs = [compare_with_opencv(model, kind, onnx_path, inputs)[0]
             for inputs in (dummy_inputs(kind, size, feature_size=feature_size), crop_inputs)]
    if kind == "hand_locator" and getattr(model, "max_batch", 0) != 1:
        diffs.append(mirror_batch_difference(model, onnx_path, crop_inputs))
    # A locator of max_batch 1 (a ViT's static token shapes) is run twice for the mirror read, each
    # pass at batch 1: the checks above.
    diff = max(diffs)
    log(f"{name}: OpenCV vs PyTorch max abs diff {diff:.3g} (tolerance {tolerance:g})")
    if not diff <= tolerance:
        raise RuntimeError(f"{onnx_path}: OpenCV output differs from PyTorch by {diff:.3g} > {tolerance:g}")
    uniformity = attention_uniformity(model, crop_inputs)
    sensitivity = scale_sensitivity(model, crop_inputs, kind)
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
                                       uniformity, sensitivity, features)
        log(f"{name}: parity fixture {fixture}")
    return {"graph_fixes": graph_fixes, "opencv_max_abs_diff": diff, "attention_uniformity": uniformity,
            "attention_scale_sensitivity": sensitivity, "fixture": fixture}


def export_staged(model, kind, name, out_dir, size, fixture_dir, tool, **verify):
    """export_and_verify into a staging folder inside `out_dir`, then <name>.onnx into `out_dir` and the
    parity fixture into `fixture_dir` (none when it is empty): a failed check replaces nothing (the
    previous model, its sidecar and its fixtures stay). Returns (onnx path, report); a failed check is
    a SystemExit naming `tool`."""
    import shutil
    import tempfile
    os.makedirs(out_dir, exist_ok=True)
    staging = tempfile.mkdtemp(prefix=f".{name}_export_", dir=out_dir)
    onnx_path = os.path.join(out_dir, f"{name}.onnx")
    try:
        staged_onnx = os.path.join(staging, f"{name}.onnx")
        report = export_and_verify(model, kind, name, staged_onnx, size,
                                   fixture_dir=os.path.join(staging, "fixture") if fixture_dir else None, **verify)
        os.replace(staged_onnx, onnx_path)
        if fixture_dir:
            os.makedirs(fixture_dir, exist_ok=True)
            for file_name in os.listdir(os.path.join(staging, "fixture")):
                shutil.move(os.path.join(staging, "fixture", file_name), os.path.join(fixture_dir, file_name))
            report["fixture"] = os.path.join(fixture_dir, f"{name}_parity.json")
    except RuntimeError as err:
        raise SystemExit(f"{tool}: {err} (nothing in {out_dir} was replaced)")
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return onnx_path, report


def write_sidecar(path, sidecar):
    staged = path + ".tmp"
    with open(staged, "w", encoding="utf-8") as f:
        json.dump(sidecar, f, indent=2)
        f.write("\n")
    os.replace(staged, path)  # a half-written sidecar never replaces a good one
