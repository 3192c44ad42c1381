"""A pretrained ONNX network's front part as a PyTorch module (e.g. the person detector's backbone
as a trainable feature extractor for a gesture head; docs/EXPERIMENTS.md section 2).

`OnnxTrunk(path, outputs)` keeps only the nodes the named outputs depend on and runs them in the
file's order. It knows the few operators a convolutional backbone of models/person_detector.onnx
uses (Conv, LeakyRelu, MaxPool, Concat, Add, Resize by a constant scale) and refuses any other
node it would need, naming it, so that a different file fails at load rather than computing
something else. Weights become parameters (trainable if wanted, frozen by `requires_grad_(False)`).
"""
import onnx
import torch
from onnx import helper, numpy_helper
from torch import nn

SUPPORTED = ("Conv", "LeakyRelu", "MaxPool", "Concat", "Add", "Resize")


def _attrs(node):
    return {a.name: helper.get_attribute_value(a) for a in node.attribute}


def _symmetric_pads(node, pads):
    if pads and (pads[:len(pads) // 2] != pads[len(pads) // 2:]):
        raise ValueError(f"onnx trunk: node {node.name or node.output[0]} has asymmetric pads {pads}")
    return tuple(pads[:len(pads) // 2]) if pads else 0


class OnnxTrunk(nn.Module):
    def __init__(self, path, outputs, input_name="input"):
        super().__init__()
        model = onnx.load(path)
        graph = model.graph
        inits = {i.name: numpy_helper.to_array(i) for i in graph.initializer}
        producer = {out: node for node in graph.node for out in node.output}
        missing = [o for o in outputs if o not in producer]
        if missing:
            raise ValueError(f"onnx trunk: {path} has no tensors named {missing}")
        needed, stack = set(), list(outputs)
        while stack:
            name = stack.pop()
            if name in needed or name == input_name or name in inits:
                continue
            if name not in producer:
                raise ValueError(f"onnx trunk: {path}: nothing produces {name!r}")
            needed.add(name)
            stack.extend(i for i in producer[name].input if i)
        self.input_name, self.outputs = input_name, list(outputs)
        self.steps = []  # (op, inputs, output, module key or constant)
        self.layers = nn.ModuleDict()
        for index, node in enumerate(graph.node):
            if node.output[0] not in needed:
                continue
            if node.op_type not in SUPPORTED:
                raise ValueError(f"onnx trunk: {path}: node {node.name or node.output[0]} is a {node.op_type}; "
                                 f"this trunk runs only {SUPPORTED}")
            a = _attrs(node)
            key = f"n{index}"
            if node.op_type == "Conv":
                w = torch.from_numpy(inits[node.input[1]].copy())
                conv = nn.Conv2d(w.shape[1] * a.get("group", 1), w.shape[0], tuple(w.shape[2:]),
                                 stride=tuple(a.get("strides", [1, 1])), padding=_symmetric_pads(node, a.get("pads")),
                                 dilation=tuple(a.get("dilations", [1, 1])), groups=a.get("group", 1),
                                 bias=len(node.input) > 2)
                conv.weight.data.copy_(w)
                if len(node.input) > 2:
                    conv.bias.data.copy_(torch.from_numpy(inits[node.input[2]].copy()))
                self.layers[key] = conv
                self.steps.append(("module", [node.input[0]], node.output[0], key))
            elif node.op_type == "LeakyRelu":
                self.layers[key] = nn.LeakyReLU(a.get("alpha", 0.01))
                self.steps.append(("module", [node.input[0]], node.output[0], key))
            elif node.op_type == "MaxPool":
                if a.get("ceil_mode", 0):
                    raise ValueError(f"onnx trunk: MaxPool {node.output[0]} with ceil_mode is not supported")
                self.layers[key] = nn.MaxPool2d(tuple(a["kernel_shape"]), tuple(a.get("strides", [1, 1])),
                                                _symmetric_pads(node, a.get("pads")))
                self.steps.append(("module", [node.input[0]], node.output[0], key))
            elif node.op_type == "Concat":
                self.steps.append(("concat", list(node.input), node.output[0], a["axis"]))
            elif node.op_type == "Add":
                self.steps.append(("add", list(node.input), node.output[0], None))
            else:  # Resize by constant scales, bilinear, half-pixel (what the TF.js converter wrote)
                scales = inits.get(node.input[2]) if len(node.input) > 2 else None
                mode = a.get("mode", b"nearest").decode()
                transform = a.get("coordinate_transformation_mode", b"half_pixel").decode()
                if scales is None or len(scales) != 4 or list(scales[:2]) != [1.0, 1.0] or mode != "linear" \
                        or transform != "half_pixel":
                    raise ValueError(f"onnx trunk: Resize {node.output[0]}: only constant-scale half-pixel "
                                     f"bilinear is supported (mode {mode}, {transform}, scales {scales})")
                self.steps.append(("resize", [node.input[0]], node.output[0], (float(scales[2]), float(scales[3]))))

    def forward(self, x):
        values = {self.input_name: x}
        for op, inputs, output, arg in self.steps:
            if op == "module":
                values[output] = self.layers[arg](values[inputs[0]])
            elif op == "concat":
                values[output] = torch.cat([values[i] for i in inputs], arg)
            elif op == "add":
                values[output] = values[inputs[0]] + values[inputs[1]]
            else:
                values[output] = nn.functional.interpolate(values[inputs[0]], scale_factor=arg, mode="bilinear",
                                                           align_corners=False)
        return [values[o] for o in self.outputs]
