"""onnx_backbone.OnnxTrunk: the person detector's backbone as a PyTorch module computes what OpenCV
computes from the same file, keeps only the nodes its outputs need, can be trained, and refuses a
graph it cannot run instead of computing something else."""
import os
import shutil
import tempfile
import unittest

import cv2
import numpy as np
import onnx
import torch
from onnx import TensorProto, helper

HERE = os.path.dirname(os.path.abspath(__file__))
from training.urgr_train.onnx_backbone import OnnxTrunk

DETECTOR = os.path.join(HERE, "..", "..", "models", "person_detector.onnx")
_P = "PartitionedCall/onnx_tf_prefix_"
# the backbone's stride-16 and stride-32 outputs and the feature pyramid's stride-8 sum (two Resizes)
OUTPUTS = [_P + "Concat_42", _P + "Concat_62", _P + "Add_107"]


class OnnxTrunkTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="urgr_onnx_trunk_test_")
        self.addCleanup(shutil.rmtree, self.dir, ignore_errors=True)

    def test_matches_opencv_on_the_shipped_detector(self):
        trunk = OnnxTrunk(DETECTOR, OUTPUTS).eval()
        x = np.random.default_rng(0).normal(0, 1, (2, 3, 96, 128)).astype(np.float32)
        with torch.no_grad():
            ours = trunk(torch.from_numpy(x))
        net = cv2.dnn.readNetFromONNX(DETECTOR)
        net.setInput(x)
        theirs = net.forward(["onnx_node_output_0!" + o for o in OUTPUTS])
        self.assertEqual([tuple(t.shape) for t in ours], [(2, 256, 6, 8), (2, 512, 3, 4), (2, 128, 12, 16)])
        for a, b in zip(ours, theirs):
            self.assertLess(float(np.abs(a.numpy() - b).max()), 1e-4 * max(1.0, float(np.abs(b).max())))

    def test_keeps_only_the_nodes_its_outputs_need(self):
        early = OnnxTrunk(DETECTOR, [_P + "Concat_27"])
        full = OnnxTrunk(DETECTOR, OUTPUTS)
        self.assertLess(len(early.steps), len(full.steps))
        self.assertFalse(any(op == "resize" for op, *_ in early.steps))

    def test_its_weights_train(self):
        trunk = OnnxTrunk(DETECTOR, [_P + "Concat_27"])
        before = [p.detach().clone() for p in trunk.parameters()]
        opt = torch.optim.SGD(trunk.parameters(), lr=0.1)
        trunk(torch.ones(1, 3, 64, 64))[0].square().mean().backward()
        opt.step()
        self.assertTrue(any(not torch.equal(a, b) for a, b in zip(before, trunk.parameters())))

    def _graph(self, node, path):
        graph = helper.make_graph([node], "g", [helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, 4, 4])],
                                  [helper.make_tensor_value_info("y", TensorProto.FLOAT, None)])
        onnx.save(helper.make_model(graph), path)
        return path

    def test_refuses_an_operator_it_does_not_run(self):
        path = self._graph(helper.make_node("Sigmoid", ["input"], ["y"]), os.path.join(self.dir, "s.onnx"))
        with self.assertRaisesRegex(ValueError, "Sigmoid"):
            OnnxTrunk(path, ["y"])

    def test_refuses_asymmetric_pads_and_unknown_outputs(self):
        path = self._graph(helper.make_node("MaxPool", ["input"], ["y"], kernel_shape=[2, 2], pads=[0, 0, 1, 1]),
                           os.path.join(self.dir, "p.onnx"))
        with self.assertRaisesRegex(ValueError, "asymmetric pads"):
            OnnxTrunk(path, ["y"])
        with self.assertRaisesRegex(ValueError, "no tensors named"):
            OnnxTrunk(DETECTOR, ["not_a_tensor"])


if __name__ == "__main__":
    unittest.main()
