"""Export of the hand stage (hand locator, hand classifier) for OpenCV 4.6: tiny models match PyTorch
in cv2.dnn, the sidecars carry what the C++ HandStage checks, the parity fixtures reproduce, and
export_onnx.py takes train_hand.py checkpoints (with --min-val-accuracy on the hand classifier)."""
import json
import os
import shutil
import tempfile
import unittest

import cv2
import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
from training.urgr_train import GESTURES
from training.urgr_train.export import build_sidecar, export_and_verify, model_inputs_for_crop
from training.urgr_train.hand_models import build_hand_classifier, build_hand_locator
from training.urgr_train.onnx_tools import opencv_forward, sha256_of
from training.urgr_train.preprocess import to_tensor
from training import export_onnx

LOCATOR = {"image_size": 32, "stem_channels": [4, 8], "deep_channels": [8, 12]}
CLASSIFIER = {"image_size": 16, "channels": [4, 8, 8, 8], "features": 12, "hidden": 8, "dropout": 0.0}
QUIET = {"log": lambda *_: None}


def read_json(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def with_batchnorm_statistics(model, seed=0):
    """Non-trivial BatchNorm statistics, so a BatchNorm folded wrongly would show in the outputs."""
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.running_mean.copy_(torch.rand(m.num_features, generator=generator) - 0.5)
                m.running_var.copy_(torch.rand(m.num_features, generator=generator) + 0.5)
    return model.eval()


class HandExportTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="urgr_export_hand_test_")
        self.addCleanup(shutil.rmtree, self.dir, ignore_errors=True)
        torch.manual_seed(0)

    def test_locator_matches_in_opencv_and_its_fixture_reproduces(self):
        model = with_batchnorm_statistics(build_hand_locator(**LOCATOR))
        path = os.path.join(self.dir, "hand_locator.onnx")
        report = export_and_verify(model, "hand_locator", "hand_locator", path, 32, fixture_dir=self.dir, **QUIET)
        self.assertLessEqual(report["opencv_max_abs_diff"], 1e-4)
        self.assertIsNone(report["attention_uniformity"])
        fixture = read_json(report["fixture"])
        self.assertEqual(fixture["onnx_sha256"], sha256_of(path))
        self.assertEqual(fixture["grid"], 8)
        crop = cv2.imread(os.path.join(self.dir, fixture["input_png"]))
        heatmap, logits, features = opencv_forward(path, {"input": to_tensor(crop)[None].numpy()},
                                                   ["heatmap", "logits", "features"])
        self.assertEqual(heatmap.shape, (1, 64))
        self.assertEqual(features.shape, (1, 12))
        self.assertLessEqual(float(np.abs(heatmap[0] - fixture["output"]["heatmap"]).max()), 1e-4)
        self.assertLessEqual(float(np.abs(logits[0] - fixture["output"]["logits"]["logits"]).max()), 1e-4)
        self.assertLessEqual(float(np.abs(features[0] - fixture["output"]["features"]).max()), 1e-4)
        self.assertEqual(fixture["output"]["peak_cell"], int(heatmap.argmax()))
        peak = np.exp(heatmap[0] - heatmap.max())
        self.assertAlmostEqual(fixture["output"]["peak_probability"], float(peak.max() / peak.sum()), places=5)

    def test_classifier_takes_both_inputs_and_its_fixture_holds_the_features(self):
        model = with_batchnorm_statistics(build_hand_classifier(**CLASSIFIER))
        path = os.path.join(self.dir, "hand_classifier.onnx")
        report = export_and_verify(model, "hand_classifier", "hand_classifier", path, 16, fixture_dir=self.dir, **QUIET)
        self.assertLessEqual(report["opencv_max_abs_diff"], 1e-4)
        fixture = read_json(report["fixture"])
        features = np.asarray(fixture["person_features"], np.float32)[None]
        self.assertEqual(features.shape, (1, 12))
        hand = cv2.imread(os.path.join(self.dir, fixture["input_png"]))
        got = opencv_forward(path, {"hand": to_tensor(hand)[None].numpy(), "person_features": features}, ["logits"])[0]
        self.assertLessEqual(float(np.abs(got[0] - fixture["output"]["logits"]).max()), 1e-4)
        # The features reach the logits (a graph that dropped its second input would still "match").
        other = opencv_forward(path, {"hand": to_tensor(hand)[None].numpy(), "person_features": features * 0}, ["logits"])[0]
        self.assertGreater(float(np.abs(other - got).max()), 1e-3)

    def assert_exported_and_uses_both_inputs(self, model):
        """Exports the hand classifier `model` (16-px crop), checks its parity fixture in cv2.dnn and that
        both inputs reach the logits (a graph that dropped one would still "match"); returns its path."""
        path = os.path.join(self.dir, "hand_classifier.onnx")
        report = export_and_verify(model, "hand_classifier", "hand_classifier", path, 16, fixture_dir=self.dir, **QUIET)
        self.assertLessEqual(report["opencv_max_abs_diff"], 1e-4)
        fixture = read_json(report["fixture"])
        features = np.asarray(fixture["person_features"], np.float32)[None]
        hand = to_tensor(cv2.imread(os.path.join(self.dir, fixture["input_png"])))[None].numpy()
        got = opencv_forward(path, {"hand": hand, "person_features": features}, ["logits"])[0]
        self.assertLessEqual(float(np.abs(got[0] - fixture["output"]["logits"]).max()), 1e-4)
        without_features = opencv_forward(path, {"hand": hand, "person_features": features * 0}, ["logits"])[0]
        without_hand = opencv_forward(path, {"hand": hand * 0, "person_features": features}, ["logits"])[0]
        self.assertGreater(float(np.abs(without_features - got).max()), 1e-3)
        self.assertGreater(float(np.abs(without_hand - got).max()), 1e-3)
        return path

    def test_a_sum_fusion_classifier_matches_in_opencv_and_uses_both_inputs(self):
        model = with_batchnorm_statistics(build_hand_classifier(fusion="sum", **CLASSIFIER))
        with torch.no_grad():  # a random tiny trunk varies little with its input: make the hand term visible
            model.hand_head[-1].weight.mul_(100)
        self.assert_exported_and_uses_both_inputs(model)

    def test_a_gvit_locator_matches_in_opencv_one_image_at_a_time_and_its_sidecar_says_so(self):
        for readout in ("mean", "heat"):
            config = {"arch": "gvit", "image_size": 32,
                      "gvit": {"gcn_channels": [4, 8], "patch": 8, "dim": 16, "depth": 1, "heads": 2, "readout": readout}}
            model = build_hand_locator(**config).eval()
            self.assertEqual((model.grid, model.feature_size), (8, 16 if readout == "mean" else 32))
            path = os.path.join(self.dir, f"hand_locator_{readout}.onnx")
            report = export_and_verify(model, "hand_locator", "hand_locator", path, 32, fixture_dir=self.dir, **QUIET)
            self.assertLessEqual(report["opencv_max_abs_diff"], 1e-4)
            sidecar = build_sidecar("hand_locator", os.path.basename(path), path, "hand_locator", 32, config,
                                    grid=model.grid, feature_size=model.feature_size, max_batch=model.max_batch)
            self.assertEqual(sidecar["input"]["max_batch"], 1)
        # So is an ensemble with a GViT member.
        ensemble = build_hand_locator(members=[LOCATOR, config], heatmap_weights=[1, 0])
        self.assertEqual(ensemble.max_batch, 1)
        # A flat heat map weighs every token alike: the tokens at the hand are then their plain mean.
        with torch.no_grad():
            for head in (model.token_heat, model.pixel_heat):
                head.weight.zero_()
                head.bias.zero_()
            heat, _, features = model(torch.rand(2, 3, 32, 32) * 2 - 1)
        self.assertEqual(float(heat.abs().max()), 0.0)
        torch.testing.assert_close(features[:, 16:], features[:, :16])
        # The CNN locator takes a batch: no max_batch in its sidecar.
        cnn = build_hand_locator(**LOCATOR).eval()
        path = os.path.join(self.dir, "hand_locator_cnn.onnx")
        export_and_verify(cnn, "hand_locator", "hand_locator", path, 32, **QUIET)
        self.assertNotIn("max_batch", build_sidecar("hand_locator", "hand_locator_cnn.onnx", path, "hand_locator", 32,
                                                    LOCATOR, grid=cnn.grid, feature_size=cnn.feature_size,
                                                    max_batch=getattr(cnn, "max_batch", 0))["input"])

    def test_a_gvit_trunk_classifier_matches_in_opencv_and_uses_both_inputs(self):
        gvit = {"gcn_channels": [4, 8], "patch": 4, "dim": 16, "depth": 1, "heads": 2}
        model = build_hand_classifier(fusion="late", aux_head=True, trunk="gvit", gvit=gvit, **CLASSIFIER).eval()
        self.assertEqual(model.trunk.vit.n_patches, 16)  # a 16-px crop, 4-px patches
        with torch.no_grad():  # a random tiny trunk varies little with its input: make the hand term visible
            model.hand_head.weight.mul_(100)
        path = self.assert_exported_and_uses_both_inputs(model)
        # Read back as a checkpoint it cannot be (the import maps convolutions and linear layers): said so.
        sidecar = {"format": "urgr-model-sidecar", "version": 1, "model": "hand_classifier",
                   "onnx_sha256": sha256_of(path),
                   "architecture": dict(CLASSIFIER, fusion="late", aux_head=True, trunk="gvit", gvit=gvit)}
        with open(path[:-len(".onnx")] + ".json", "w", encoding="utf-8") as f:
            json.dump(sidecar, f)
        from training.urgr_train.onnx_import import checkpoint_from_onnx
        with self.assertRaises(SystemExit) as refused:
            checkpoint_from_onnx(path, "hand_classifier")
        self.assertIn("'gvit' trunk", str(refused.exception))

    def test_sidecars_carry_what_the_runtime_checks(self):
        locator = with_batchnorm_statistics(build_hand_locator(**LOCATOR))
        classifier = with_batchnorm_statistics(build_hand_classifier(**CLASSIFIER))
        for name, kind, model, size in (("hand_locator", "hand_locator", locator, 32),
                                        ("hand_classifier", "hand_classifier", classifier, 16)):
            export_and_verify(model, kind, name, os.path.join(self.dir, f"{name}.onnx"), size, **QUIET)
        loc = build_sidecar("hand_locator", "hand_locator.onnx", os.path.join(self.dir, "hand_locator.onnx"),
                            "hand_locator", 32, LOCATOR, grid=locator.grid, feature_size=locator.feature_size)
        self.assertEqual(loc["model"], "hand_locator")
        self.assertEqual(loc["output"]["names"], ["heatmap", "logits", "features"])
        self.assertEqual((loc["output"]["kind"], loc["output"]["grid"], loc["output"]["features"]), ("hand_heatmap", 8, 12))
        self.assertEqual(loc["classes"], GESTURES)
        self.assertEqual(loc["crop"]["rule"], "diag_over_a")
        cls = build_sidecar("hand_classifier", "hand_classifier.onnx", os.path.join(self.dir, "hand_classifier.onnx"),
                            "hand_classifier", 16, CLASSIFIER, feature_size=12, side_over_box_height=0.28)
        self.assertEqual(cls["input"]["name"], "hand")
        self.assertEqual(cls["inputs"], {"person_features": {"name": "person_features", "size": 12,
                                                             "source": "the hand locator's features output, unchanged"}})
        self.assertEqual({k: cls["hand_crop"][k] for k in ("rule", "side_over_box_height", "centre", "border")},
                         {"rule": "square_side_over_box_height", "side_over_box_height": 0.28,
                          "centre": "hand_locator_argmax", "border": "replicate"})
        self.assertEqual(cls["output"]["kind"], "class_logits")
        self.assertNotIn("crop", cls, "the hand classifier never sees the person crop")
        with self.assertRaises(ValueError):
            build_sidecar("hand_classifier", "x.onnx", os.path.join(self.dir, "hand_classifier.onnx"),
                          "hand_classifier", 16, CLASSIFIER, feature_size=12, side_over_box_height=0)
        with self.assertRaises(ValueError):
            build_sidecar("hand_locator", "x.onnx", os.path.join(self.dir, "hand_locator.onnx"),
                          "hand_locator", 32, LOCATOR, feature_size=12)

    def _checkpoint(self, task, accuracy, hand_crop=True):
        """A checkpoint as train_hand.py (engine.fit) writes it."""
        if task == "hand_locator":
            config, model = LOCATOR, build_hand_locator(**LOCATOR)
        else:
            config, model = CLASSIFIER, build_hand_classifier(**CLASSIFIER)
        state = {"task": task, "kind": task, "config": config, "model": model.state_dict(), "classes": list(GESTURES),
                 "val": {"epoch": 0, "metric": accuracy}, "epoch": 0, "step": 10, "args": {"crop_a": 6.5}}
        if task == "hand_classifier" and hand_crop:
            state["hand_crop"] = {"rule": "square_side_over_box_height", "side_over_box_height": 0.3,
                                  "centre": "hand_locator_argmax", "border": "replicate"}
            state["locator"] = {"checkpoint": "/runs/hand_locator/best.pt", "epoch": 3}
        path = os.path.join(self.dir, f"{task}_{accuracy}_{hand_crop}.pt")
        torch.save(state, path)
        return path

    def test_export_onnx_writes_both_hand_models_from_train_hand_checkpoints(self):
        out, fixtures = os.path.join(self.dir, "models"), os.path.join(self.dir, "fixtures")
        for task in ("hand_locator", "hand_classifier"):
            export_onnx.main(["--checkpoint", self._checkpoint(task, 0.95), "--out-dir", out, "--fixture-dir", fixtures])
            sidecar = read_json(os.path.join(out, f"{task}.json"))
            self.assertEqual(sidecar["model"], task)
            self.assertEqual(sidecar["onnx_sha256"], sha256_of(os.path.join(out, f"{task}.onnx")))
            self.assertEqual(read_json(os.path.join(fixtures, f"{task}_parity.json"))["onnx_sha256"], sidecar["onnx_sha256"])
        classifier = read_json(os.path.join(out, "hand_classifier.json"))
        self.assertEqual(classifier["hand_crop"]["side_over_box_height"], 0.3, "the checkpoint's, not the default")
        self.assertEqual(classifier["training"]["locator"]["checkpoint"], "/runs/hand_locator/best.pt")
        self.assertEqual(read_json(os.path.join(out, "hand_locator.json"))["output"]["grid"], 8)
        self.assertEqual(classifier["hand_crop"]["centre"], "hand_locator_argmax")
        # A classifier trained on window-mean centres keeps its rule in the sidecar.
        windowed = self._checkpoint("hand_classifier", 0.95)
        state = torch.load(windowed, map_location="cpu")
        state["hand_crop"].update(centre="hand_locator_window_mean", window_radius=2)
        torch.save(state, windowed)
        export_onnx.main(["--checkpoint", windowed, "--out-dir", out, "--fixture-dir", ""])
        hand_crop = read_json(os.path.join(out, "hand_classifier.json"))["hand_crop"]
        self.assertEqual((hand_crop["centre"], hand_crop["window_radius"]), ("hand_locator_window_mean", 2))
        state["hand_crop"]["centre"] = "soft_argmax"
        torch.save(state, windowed)
        with self.assertRaises(SystemExit) as refused:
            export_onnx.main(["--checkpoint", windowed, "--out-dir", out, "--fixture-dir", ""])
        self.assertIn("soft_argmax", str(refused.exception))

    def test_min_val_accuracy_gates_the_hand_classifier(self):
        out = os.path.join(self.dir, "models")
        argv = ["--out-dir", out, "--fixture-dir", ""]
        with self.assertRaises(SystemExit) as refused:
            export_onnx.main(["--checkpoint", self._checkpoint("hand_classifier", 0.4), "--min-val-accuracy", "0.9"] + argv)
        self.assertIn("validation accuracy 0.4 < --min-val-accuracy 0.9", str(refused.exception))
        self.assertFalse(os.path.exists(os.path.join(out, "hand_classifier.onnx")))
        export_onnx.main(["--checkpoint", self._checkpoint("hand_classifier", 0.95), "--min-val-accuracy", "0.9"] + argv)
        self.assertTrue(os.path.isfile(os.path.join(out, "hand_classifier.onnx")))
        # The locator's metric is a hand hit rate, not a gesture accuracy: the gate does not apply.
        with self.assertRaises(SystemExit) as wrong_task:
            export_onnx.main(["--checkpoint", self._checkpoint("hand_locator", 0.95), "--min-val-accuracy", "0.9"] + argv)
        self.assertIn("hand_locator", str(wrong_task.exception))

    def test_a_hand_classifier_without_its_hand_crop_rule_is_refused(self):
        with self.assertRaises(SystemExit) as refused:
            export_onnx.main(["--checkpoint", self._checkpoint("hand_classifier", 0.95, hand_crop=False),
                              "--out-dir", os.path.join(self.dir, "models"), "--fixture-dir", ""])
        self.assertIn("hand_crop", str(refused.exception))

    def test_inputs_for_the_classifier_need_features(self):
        with self.assertRaises(ValueError):
            model_inputs_for_crop("hand_classifier", np.zeros((16, 16, 3), np.uint8))


if __name__ == "__main__":
    unittest.main()
