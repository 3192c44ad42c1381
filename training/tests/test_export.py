"""Export to ONNX for OpenCV 4.6: tiny models match PyTorch in cv2.dnn, the Identity fix, the
attention check, the parity fixture and sidecar contents."""
import json
import os
import shutil
import subprocess
import tempfile
import unittest

import numpy as np
import onnx
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
from training.urgr_train import GESTURES
from training.urgr_train.export import export_and_verify, scale_sensitivity, model_inputs_for_crop, parity_crop
from training.urgr_train.models import GViT, HQNet
from training.urgr_train.onnx_tools import opencv_forward, sha256_of
from training import export_onnx


def read_json(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


class ExportTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="urgr_export_test_")
        self.addCleanup(shutil.rmtree, self.dir, ignore_errors=True)

    def test_untrained_gvit_has_no_identity_nodes_and_matches(self):
        torch.manual_seed(0)
        model = GViT(image_size=32, gcn_channels=(4, 8), patch=8, dim=16, depth=2, heads=2).eval()
        path = os.path.join(self.dir, "g.onnx")
        report = export_and_verify(model, "classifier", "g", path, 32, allow_uniform=True, log=lambda *_: None)
        # Fresh LayerNorms share identical weights: torch.onnx turns them into Identity(initializer).
        self.assertGreater(report["graph_fixes"]["identity_initialisers_folded"], 0)
        self.assertNotIn("Identity", {n.op_type for n in onnx.load(path).graph.node})
        self.assertLessEqual(report["opencv_max_abs_diff"], 1e-4)

    def test_gvit_with_self_loops_matches_in_opencv(self):
        torch.manual_seed(0)
        model = GViT(image_size=32, gcn_channels=(4, 8), patch=8, dim=16, depth=1, heads=2, gcn_self_loops=True).eval()
        report = export_and_verify(model, "classifier", "g", os.path.join(self.dir, "s.onnx"), 32, allow_uniform=True,
                                   log=lambda *_: None)
        self.assertLessEqual(report["opencv_max_abs_diff"], 1e-4)

    def test_uniform_attention_is_refused(self):
        torch.manual_seed(0)
        model = GViT(image_size=32, gcn_channels=(4, 8), patch=8, dim=16, depth=1, heads=2).eval()
        with torch.no_grad():
            for block in model.vit.blocks:
                block.attn.qkv.weight[:32] = 0.0   # q = k = const: perfectly uniform attention
                block.attn.qkv.bias[:32] = 0.0
        self.assertEqual(scale_sensitivity(model, model_inputs_for_crop("classifier", parity_crop(32))), 0.0)
        with self.assertRaises(RuntimeError):
            export_and_verify(model, "classifier", "g", os.path.join(self.dir, "u.onnx"), 32, log=lambda *_: None)

    def _classifier_checkpoint(self, accuracy):
        torch.manual_seed(0)
        config = {"image_size": 32, "gcn_channels": [4, 8], "patch": 8, "dim": 16, "depth": 1, "heads": 2}
        path = os.path.join(self.dir, "best.pt")
        torch.save({"task": "classifier", "model_name": "gvit", "config": config, "model": GViT(**config).state_dict(),
                    "val": {"epoch": 0, "metric": accuracy}, "args": {}}, path)
        return path

    def test_classifier_below_min_val_accuracy_is_not_exported(self):
        # make_default_models.sh relies on this gate: a 30%-accurate GViT in models/ would make
        # urgr_node publish wrong gestures as recognitions.
        checkpoint = self._classifier_checkpoint(0.30)
        out = os.path.join(self.dir, "models")
        argv = ["--checkpoint", checkpoint, "--out-dir", out, "--fixture-dir", "", "--allow-uniform-attention"]
        with self.assertRaises(SystemExit) as refused:
            export_onnx.main(argv + ["--min-val-accuracy", "0.9"])
        self.assertIn("validation accuracy 0.3 < --min-val-accuracy 0.9", str(refused.exception))
        self.assertFalse(os.path.exists(os.path.join(out, "gvit.onnx")))
        export_onnx.main(argv + ["--min-val-accuracy", "0.25"])
        self.assertTrue(os.path.isfile(os.path.join(out, "gvit.onnx")))

    def test_make_test_models_writes_valid_models_and_fixtures(self):
        out = os.path.join(self.dir, "models")
        subprocess.run(["/usr/bin/python3", os.path.join(REPO, "test", "tools", "make_test_models.py"), out],
                       check=True, capture_output=True, env={**os.environ, "PYTHONPATH": REPO})
        for name in ("hqnet", "gvit"):
            sidecar = read_json(os.path.join(out, f"{name}.json"))
            fixture = read_json(os.path.join(out, f"{name}_parity.json"))
            self.assertEqual(sidecar["format"], "urgr-model-sidecar")
            self.assertEqual(sidecar["onnx_sha256"], sha256_of(os.path.join(out, f"{name}.onnx")))
            self.assertEqual(fixture["onnx_sha256"], sidecar["onnx_sha256"])
            self.assertGreater(fixture["attention_scale_sensitivity"], 10 * fixture["tolerance_max_abs"])
        gvit = read_json(os.path.join(out, "gvit.json"))
        self.assertEqual(gvit["classes"], GESTURES)
        self.assertEqual(gvit["output"]["kind"], "class_logits")
        hq = read_json(os.path.join(out, "hqnet.json"))
        self.assertEqual(hq["preprocess"]["canny"]["input"], "edges")
        self.assertEqual(hq["output"]["names"][0], "restored")
        # The raw expected output reproduces in cv2.dnn from the committed PNG + the sidecar's steps.
        import cv2
        from training.urgr_train.preprocess import canny_edges, to_tensor
        fixture = read_json(os.path.join(out, "hqnet_parity.json"))
        crop = cv2.imread(os.path.join(out, fixture["input_png"]))
        expected = np.fromfile(os.path.join(out, fixture["output"]["raw_f32_le"]), "<f4").reshape(fixture["output"]["shape"])
        got = opencv_forward(os.path.join(out, "hqnet.onnx"),
                             {"input": to_tensor(crop)[None].numpy(), "edges": canny_edges(crop)[None, None]},
                             ["restored"])[0]
        self.assertLessEqual(float(np.abs(got - expected).max()), 1e-4)
        edges = cv2.imread(os.path.join(out, fixture["edges_png"]), cv2.IMREAD_GRAYSCALE)
        self.assertEqual(int((edges > 0).sum()), fixture["edges_nonzero"])

    def test_hqnet_export_keeps_batchnorm_in_eval(self):
        torch.manual_seed(1)
        model = HQNet(image_size=32, width=4, edge_width=4, latent=(4, 8, 8)).eval()
        inputs = model_inputs_for_crop("hqnet", parity_crop(32))
        with torch.no_grad():
            before = model(*inputs)
        export_and_verify(model, "hqnet", "h", os.path.join(self.dir, "h.onnx"), 32, allow_uniform=True,
                          log=lambda *_: None)
        self.assertFalse(model.training)
        with torch.no_grad():
            self.assertTrue(torch.equal(before, model(*inputs)))


if __name__ == "__main__":
    unittest.main()
