"""Post-processing of exported ONNX graphs for OpenCV 4.6 DNN, and OpenCV inference helpers."""
import hashlib

import numpy as np
import onnx
from onnx import numpy_helper


def fold_identity_initialisers(model):
    """torch.onnx deduplicates identical parameters (e.g. fresh LayerNorm weights) into
    Identity(initializer) nodes, which OpenCV 4.6 rejects; give each output its own initializer.
    Returns the number of nodes removed."""
    graph = model.graph
    initialisers = {init.name: init for init in graph.initializer}
    removed = 0
    for node in list(graph.node):
        if node.op_type == "Identity" and node.input[0] in initialisers:
            copy = numpy_helper.from_array(numpy_helper.to_array(initialisers[node.input[0]]), node.output[0])
            graph.initializer.append(copy)
            initialisers[copy.name] = copy
            graph.node.remove(node)
            removed += 1
    return removed


def postprocess(path):
    """Rewrite the ONNX file at `path` in place for OpenCV; returns a short description."""
    model = onnx.load(path)
    removed = fold_identity_initialisers(model)
    onnx.checker.check_model(model)
    onnx.save(model, path)
    return {"identity_initialisers_folded": removed}


def sha256_of(path):
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def opencv_forward(path, inputs, output_names=None, threads=2):
    """Runs the ONNX at `path` with cv2.dnn on a dict name -> float32 NCHW array."""
    import cv2
    cv2.setNumThreads(threads)
    net = cv2.dnn.readNetFromONNX(str(path))
    for name, array in inputs.items():
        net.setInput(np.ascontiguousarray(array, dtype=np.float32), name)
    if output_names:
        return [np.asarray(o) for o in net.forward(list(output_names))]
    return [np.asarray(net.forward())]
