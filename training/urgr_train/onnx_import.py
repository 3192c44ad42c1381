"""The shipped hand-stage models back into PyTorch: an exported ONNX (export_onnx.py) and its JSON
sidecar become a checkpoint in train_hand.py's format, so that

- evaluate.py and fuse_hand.py read `models/hand_locator.onnx` / `models/hand_classifier.onnx`
  directly (the model card's numbers reproduce without the training run's .pt files), and
- train_hand.py --init-from models/single_locator/hand_locator.onnx fine-tunes a shipped locator (a lab's own
  recordings: models/README.md 'Retraining on your own recordings').

The export folds every BatchNorm into the convolution before it (W' = W g / s, b' = beta - mu g / s),
so the running statistics are gone. The import puts each folded conv back with an identity BatchNorm
that carries b' (running mean 0, running variance 1 - eps, gain 1): in eval mode that is exactly the
exported graph. In training mode such a BatchNorm would normalise by the batch instead, which is
another function, so calibrate_batchnorm() measures each BatchNorm's input on real crops and moves
those statistics into it, undoing its normalisation with the gain and bias: still exactly the
exported function in eval mode, and close to it in training mode, where fine-tuning starts.

Every import is checked: the file's sha256 against the sidecar, every weight's shape, and the
rebuilt net's outputs against OpenCV's run of the same ONNX (max abs difference under 1e-4)."""
import json
import os

import numpy as np
import torch
import torch.nn as nn

from .export import compare_with_opencv, dummy_inputs
from .hand_models import batchnorm_after, build_hand_classifier, build_hand_locator
from .onnx_tools import sha256_of

SIDECAR_FORMAT = "urgr-model-sidecar"
HAND_TASKS = ("hand_locator", "hand_classifier")
IMPORT_TOLERANCE = 1e-4


def is_onnx(path):
    return str(path).lower().endswith(".onnx")


def sidecar_path(onnx_path):
    return os.path.splitext(onnx_path)[0] + ".json"


def read_sidecar(onnx_path):
    path = sidecar_path(onnx_path)
    if not os.path.isfile(onnx_path):
        raise SystemExit(f"model not found: {onnx_path}")
    if not os.path.isfile(path):
        raise SystemExit(f"{onnx_path}: its sidecar {path} is missing (export_onnx.py writes both)")
    try:
        with open(path, encoding="utf-8") as f:
            sidecar = json.load(f)
    except (OSError, ValueError) as err:
        raise SystemExit(f"cannot read sidecar {path}: {err}") from None
    if not isinstance(sidecar, dict) or sidecar.get("format") != SIDECAR_FORMAT:
        raise SystemExit(f"{path}: not an urgr model sidecar (format {sidecar.get('format') if isinstance(sidecar, dict) else None!r})")
    return sidecar


def _modules_in_call_order(net, task):
    """The net's leaf modules in the order the exported forward() calls them (the order the exporter
    wrote the graph's nodes in); a module it never calls (the concat fusion's auxiliary hand head,
    a training-only branch) is not among them."""
    order = []
    hooks = [m.register_forward_hook(lambda mod, _i, _o: order.append(mod))
             for m in net.modules() if not list(m.children())]
    was_training = net.training
    net.eval()  # a training-mode pass would also move the BatchNorm statistics
    with torch.no_grad():
        net(*dummy_inputs(task, net.image_size, feature_size=getattr(net, "feature_size", None)))
    for h in hooks:
        h.remove()
    net.train(was_training)
    return order


def _load_graph_weights(net, task, model_proto, where):
    """Copies the ONNX initialisers into `net`: Conv nodes by call order (their weights lost their names
    when the BatchNorms were folded), Gemm nodes by the parameter names the exporter kept."""
    from onnx import numpy_helper
    init = {t.name: numpy_helper.to_array(t) for t in model_proto.graph.initializer}
    conv_nodes = [n for n in model_proto.graph.node if n.op_type == "Conv"]
    gemm_nodes = [n for n in model_proto.graph.node if n.op_type == "Gemm"]
    called = _modules_in_call_order(net, task)
    convs = [m for m in called if isinstance(m, nn.Conv2d)]
    if len(conv_nodes) != len(convs):
        raise SystemExit(f"{where}: {len(conv_nodes)} Conv nodes, but the sidecar's architecture has {len(convs)} convolutions")
    following = batchnorm_after(net)
    loaded = set()
    names = {m: n for n, m in net.named_modules()}
    with torch.no_grad():
        for node, conv in zip(conv_nodes, convs):
            weight = init.get(node.input[1])
            bias = init.get(node.input[2]) if len(node.input) > 2 else None
            if weight is None or tuple(weight.shape) != tuple(conv.weight.shape):
                raise SystemExit(f"{where}: Conv {node.name or node.output[0]} weight "
                                 f"{None if weight is None else weight.shape} does not fit {names[conv]} {tuple(conv.weight.shape)}")
            conv.weight.copy_(torch.from_numpy(np.array(weight)))
            loaded.add(names[conv] + ".weight")
            bias = np.zeros(conv.out_channels, np.float32) if bias is None else bias
            if conv.bias is not None:
                conv.bias.copy_(torch.from_numpy(np.array(bias)))
                loaded.add(names[conv] + ".bias")
                continue
            bn = following.get(conv)
            if bn is None:
                raise SystemExit(f"{where}: {names[conv]} has neither a bias nor a BatchNorm to take the graph's")
            # The folded BatchNorm as an identity that adds b' (see the module docstring).
            bn.weight.fill_(1.0)
            bn.bias.copy_(torch.from_numpy(np.array(bias)))
            bn.running_mean.zero_()
            bn.running_var.fill_(1.0 - bn.eps)
            bn.num_batches_tracked.zero_()
            loaded.update(names[bn] + s for s in (".weight", ".bias", ".running_mean", ".running_var", ".num_batches_tracked"))
        params = dict(net.named_parameters())
        for node in gemm_nodes:
            attrs = {a.name: a for a in node.attribute}
            trans_b = attrs["transB"].i if "transB" in attrs else 0
            if node.input[1] not in params or node.input[1] not in init:
                raise SystemExit(f"{where}: Gemm weight {node.input[1]!r} is not a parameter of the sidecar's architecture")
            weight = init[node.input[1]]
            weight = weight if trans_b else weight.T
            target = params[node.input[1]]
            if tuple(weight.shape) != tuple(target.shape):
                raise SystemExit(f"{where}: {node.input[1]} {weight.shape} does not fit {tuple(target.shape)}")
            target.copy_(torch.from_numpy(np.array(weight)))
            loaded.add(node.input[1])
            if len(node.input) > 2:
                bias_name = node.input[2]
                if bias_name not in params or bias_name not in init:
                    raise SystemExit(f"{where}: Gemm bias {bias_name!r} is not a parameter of the architecture")
                params[bias_name].copy_(torch.from_numpy(np.array(init[bias_name]).reshape(params[bias_name].shape)))
                loaded.add(bias_name)
    # Parameters of modules the exported function never calls are not in the graph: they keep their
    # initial values (an --init-from warm start trains them again).
    exported = {names[m] for m in called}
    missing = sorted(k for k in set(net.state_dict()) - loaded if k.rpartition(".")[0] in exported)
    if missing:
        raise SystemExit(f"{where}: the graph gives no value for {missing}")


def _check_against_opencv(net, task, onnx_path, where):
    """Largest output difference between the rebuilt net and OpenCV on the ONNX, over random inputs."""
    worst = 0.0
    for seed in (0, 1):
        inputs = dummy_inputs(task, net.image_size, seed=seed, feature_size=getattr(net, "feature_size", None))
        diff, _ = compare_with_opencv(net, task, onnx_path, inputs)
        worst = max(worst, diff)
    if not worst <= IMPORT_TOLERANCE:
        raise SystemExit(f"{where}: the rebuilt net differs from OpenCV's run of the ONNX by {worst:.3g} "
                         f"(> {IMPORT_TOLERANCE}): the graph is not the sidecar's architecture")
    return worst


def has_gvit(config):
    """Whether a hand-stage architecture block holds the paper's GViT (a locator, an ensemble member or
    the classifier's trunk)."""
    return "gvit" in (config.get("arch"), config.get("trunk")) or any(has_gvit(m) for m in config.get("members", []))


def checkpoint_from_onnx(onnx_path, task):
    """(eval-mode net, checkpoint dict) of an exported hand model, the dict in train_hand.py's format
    (task, config, model, val, hand_crop / locator / late_fusion / sr_front from the sidecar) plus
    `imported_from` {onnx, sha256, opencv_max_abs_diff}."""
    import onnx
    if task not in HAND_TASKS:
        raise ValueError(f"checkpoint_from_onnx: task must be one of {HAND_TASKS}, got {task!r}")
    sidecar = read_sidecar(onnx_path)
    where = onnx_path
    if sidecar.get("model") != task and (sidecar.get("training") or {}).get("task") != task:
        raise SystemExit(f"{where}: a {sidecar.get('model')!r} model, expected {task!r}")
    digest = sha256_of(onnx_path)
    if sidecar.get("onnx_sha256") != digest:
        raise SystemExit(f"{where}: sha256 {digest} differs from its sidecar's {sidecar.get('onnx_sha256')} "
                         "(a corrupt or replaced file)")
    config = dict(sidecar.get("architecture") or {})
    if not config:
        raise SystemExit(f"{sidecar_path(onnx_path)}: no 'architecture' block to rebuild the net from")
    if has_gvit(config):
        raise SystemExit(f"{sidecar_path(onnx_path)}: a net with the 'gvit' trunk or locator is read back from its "
                         "train_hand.py checkpoint, not from ONNX (the import maps convolution and linear layers only)")
    build = build_hand_locator if task == "hand_locator" else build_hand_classifier
    try:
        net = build(**config)
    except (TypeError, ValueError, KeyError) as err:
        raise SystemExit(f"{sidecar_path(onnx_path)}: architecture {config} cannot be built: {err}") from None
    try:
        proto = onnx.load(onnx_path)
    except Exception as err:  # a truncated or foreign file
        raise SystemExit(f"cannot read {onnx_path}: {err}") from None
    _load_graph_weights(net, task, proto, where)
    net.eval()
    diff = _check_against_opencv(net, task, onnx_path, where)
    training = sidecar.get("training") or {}
    metrics = sidecar.get("metrics") or {}
    state = {"task": task, "kind": task, "config": config, "model": net.state_dict(),
             "classes": list(sidecar.get("classes") or []), "epoch": training.get("epoch"),
             "step": training.get("steps"), "val": metrics.get("validation"), "data": training.get("data"),
             "imported_from": {"onnx": os.path.abspath(onnx_path), "sha256": digest, "opencv_max_abs_diff": diff}}
    if task == "hand_locator":
        state["sr_front"] = dict(training.get("sr_front") or {"model": "none"})
    else:
        if "hand_crop" not in sidecar:
            raise SystemExit(f"{sidecar_path(onnx_path)}: no 'hand_crop' block (the crop rule the classifier was trained on)")
        state["hand_crop"] = sidecar["hand_crop"]
        for key in ("locator", "late_fusion", "refit"):
            if training.get(key):
                state[key] = dict(training[key])
        probe = ((sidecar.get("inputs") or {}).get("person_features") or {}).get("locator_probe")
        if probe is not None:  # where the export put it (the runtime's check); back with the locator
            state["locator"] = dict(state.get("locator") or {}, probe=probe)
    return net, state


@torch.no_grad()
def calibrate_batchnorm(net, batches, max_batches=20):
    """Gives every BatchNorm2d of `net` the statistics (mean m, variance v) of its input over `batches`
    (each a tuple of the net's positional inputs) and changes its gain and bias so that the eval-mode
    function stays the same; for the identity BatchNorms of checkpoint_from_onnx the gain becomes
    sqrt(v + eps) and the bias b' + m. Training mode, which normalises by the batch, then starts near
    the imported function. Returns the number of batches read."""
    bns = [m for m in net.modules() if isinstance(m, nn.BatchNorm2d)]
    sums = {bn: [0.0, 0.0, 0] for bn in bns}

    def record(mod, inputs, _output):
        x = inputs[0].double()
        s = sums[mod]
        s[0] = s[0] + x.sum((0, 2, 3))
        s[1] = s[1] + (x * x).sum((0, 2, 3))
        s[2] += x.shape[0] * x.shape[2] * x.shape[3]

    was_training = net.training
    net.eval()
    hooks = [bn.register_forward_hook(record) for bn in bns]
    n = 0
    try:
        for inputs in batches:
            net(*inputs)
            n += 1
            if n >= max_batches:
                break
    finally:
        for h in hooks:
            h.remove()
    if n == 0:
        raise ValueError("calibrate_batchnorm: no batches")
    for bn in bns:
        total, square, count = sums[bn]
        mean = total / count
        var = (square / count - mean * mean).clamp_min(0.0)
        old_scale = bn.weight.double() / torch.sqrt(bn.running_var.double() + bn.eps)
        # eval BN(x) = (x - mu) * scale + beta must stay the same function of x:
        # new gain / sqrt(v + eps) = old scale, new beta = old beta + old scale * (m - old mu)
        new_gain = old_scale * torch.sqrt(var + bn.eps)
        new_bias = bn.bias.double() + old_scale * (mean - bn.running_mean.double())
        bn.running_mean.copy_(mean.float())
        bn.running_var.copy_(var.float())
        bn.weight.copy_(new_gain.float())
        bn.bias.copy_(new_bias.float())
    net.train(was_training)
    return n
