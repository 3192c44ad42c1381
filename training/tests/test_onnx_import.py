"""onnx_import: an exported hand model (ONNX + sidecar, BatchNorms folded) back into PyTorch. The
rebuilt net computes what the ONNX computes, carries the sidecar's contract (crop rule, SR front,
late fusion), refuses a corrupt or mismatched file, and calibrate_batchnorm() makes it trainable
without changing its eval-mode function."""
import json
import os
import shutil
import tempfile
import unittest
import unittest.mock

import torch

HERE = os.path.dirname(os.path.abspath(__file__))
from test_export_hand import CLASSIFIER, LOCATOR, with_batchnorm_statistics
from training.urgr_train import GESTURES
from training.urgr_train.export import dummy_inputs
from training.urgr_train.hand_models import build_hand_classifier, build_hand_locator
from training.urgr_train.hand_stage import load_hand_checkpoint
from training.urgr_train.onnx_import import calibrate_batchnorm, checkpoint_from_onnx
from training.urgr_train.onnx_tools import sha256_of
from training import export_onnx

LATE = dict(CLASSIFIER, fusion="late", aux_head=True)


def outputs(net, task, seed):
    inputs = dummy_inputs(task, net.image_size, seed=seed, feature_size=getattr(net, "feature_size", None))
    with torch.no_grad():
        out = net(*inputs)
    return out if isinstance(out, tuple) else (out,)


class OnnxImportTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="urgr_onnx_import_test_")
        self.addCleanup(shutil.rmtree, self.dir, ignore_errors=True)
        torch.manual_seed(0)

    def export(self, task, model, extra=None, config=None):
        """Exports `model` as export_onnx.py does from a train_hand.py checkpoint; returns the .onnx path."""
        config = config or (LOCATOR if task == "hand_locator" else LATE)
        state = {"task": task, "kind": task, "config": config, "model": model.state_dict(), "classes": list(GESTURES),
                 "val": {"epoch": 2, "metric": 0.61}, "epoch": 2, "step": 10, "args": {"crop_a": 6.5}}
        state.update(extra or {})
        path = os.path.join(self.dir, f"{task}.pt")
        torch.save(state, path)
        out = os.path.join(self.dir, "models")
        export_onnx.main(["--checkpoint", path, "--out-dir", out, "--fixture-dir", ""])
        return os.path.join(out, f"{task}.onnx")

    def test_a_locator_comes_back_as_the_net_that_was_exported(self):
        model = with_batchnorm_statistics(build_hand_locator(**LOCATOR))
        front = {"model": "hqnet", "hqnet_checkpoint": "/runs/hqnet/best.pt", "max_diag": 230.0}
        path = self.export("hand_locator", model, {"sr_front": front})
        net, state = load_hand_checkpoint(path, "hand_locator")  # the .onnx path goes through onnx_import
        self.assertFalse(net.training)
        for seed in (3, 4):
            for got, want in zip(outputs(net, "hand_locator", seed), outputs(model, "hand_locator", seed)):
                torch.testing.assert_close(got, want, atol=1e-4, rtol=0)
        self.assertEqual(state["config"], LOCATOR)
        self.assertEqual(state["sr_front"], front, "the SR front it was trained behind travels through the sidecar")
        self.assertEqual(state["val"]["metric"], 0.61)
        self.assertEqual(state["imported_from"]["sha256"], sha256_of(path))
        self.assertLessEqual(state["imported_from"]["opencv_max_abs_diff"], 1e-4)
        # The state is a checkpoint of train_hand.py's format: it loads into a fresh net.
        fresh = build_hand_locator(**state["config"])
        fresh.load_state_dict(state["model"])

    def test_a_late_fusion_classifier_keeps_its_crop_rule_and_fusion_weight(self):
        model = with_batchnorm_statistics(build_hand_classifier(**LATE))
        extra = {"hand_crop": {"rule": "square_side_over_box_height", "side_over_box_height": 0.45,
                               "centre": "hand_locator_window_mean", "window_radius": 2, "border": "replicate",
                               "locator_mirror_average": True},
                 "locator": {"checkpoint": "/runs/loc/best.pt", "epoch": 3},
                 "late_fusion": {"weight": 0.25, "hand_checkpoint": "/runs/hand/best.pt"}}
        path = self.export("hand_classifier", model, extra)
        net, state = checkpoint_from_onnx(path, "hand_classifier")
        for seed in (5, 6):
            torch.testing.assert_close(outputs(net, "hand_classifier", seed)[0], outputs(model, "hand_classifier", seed)[0],
                                       atol=1e-4, rtol=0)
        self.assertEqual(state["hand_crop"]["window_radius"], 2)
        self.assertIs(state["hand_crop"]["locator_mirror_average"], True)
        self.assertEqual(state["late_fusion"]["weight"], 0.25)
        self.assertEqual(state["locator"]["checkpoint"], "/runs/loc/best.pt")

    def test_a_concat_classifier_comes_back_without_its_training_only_head(self):
        """train_hand.py's default classifier (concat fusion, auxiliary hand head) and one whose cells
        are pooled by attention: the export leaves the auxiliary head out (the runtime never runs it),
        and the import rebuilds the exported function around it rather than refusing the file."""
        for config in (dict(CLASSIFIER, fusion="concat", aux_head=True),
                       dict(CLASSIFIER, image_size=32, fusion="late", aux_head=True, pool="attention")):  # 2 x 2 cells
            model = with_batchnorm_statistics(build_hand_classifier(**config))
            extra = {"hand_crop": {"rule": "square_side_over_box_height", "side_over_box_height": 0.45,
                                   "centre": "hand_locator_argmax", "border": "replicate"}}
            path = self.export("hand_classifier", model, extra, config)
            net, state = checkpoint_from_onnx(path, "hand_classifier")
            self.assertEqual(state["config"], config)
            for seed in (5, 6):
                torch.testing.assert_close(outputs(net, "hand_classifier", seed)[0],
                                           outputs(model, "hand_classifier", seed)[0], atol=1e-4, rtol=0)

    def test_calibration_makes_training_mode_start_at_the_imported_function(self):
        model = with_batchnorm_statistics(build_hand_locator(**LOCATOR))
        net, _ = checkpoint_from_onnx(self.export("hand_locator", model), "hand_locator")
        batch = (torch.rand(6, 3, 32, 32) * 2 - 1,)
        with torch.no_grad():
            before = net.eval()(*batch)
            uncalibrated = net.train()(*batch)  # identity BatchNorms renormalise by the batch: another function
        self.assertGreater(float((uncalibrated[0] - before[0]).abs().max()), 0.1)
        net, _ = checkpoint_from_onnx(self.export("hand_locator", model), "hand_locator")
        self.assertEqual(calibrate_batchnorm(net, [batch]), 1)
        with torch.no_grad():
            after = net.eval()(*batch)
            training_mode = net.train()(*batch)
        for a, b, t in zip(after, before, training_mode):
            torch.testing.assert_close(a, b, atol=1e-4, rtol=1e-4)  # eval mode: unchanged
            torch.testing.assert_close(t, b, atol=1e-3, rtol=1e-3)  # training mode on that batch: the same
        with self.assertRaises(ValueError):
            calibrate_batchnorm(net, [])

    def test_a_corrupt_or_mismatched_model_is_refused_with_the_reason(self):
        model = with_batchnorm_statistics(build_hand_locator(**LOCATOR))
        path = self.export("hand_locator", model)
        sidecar_path = path[:-len(".onnx")] + ".json"
        with open(sidecar_path, encoding="utf-8") as f:
            sidecar = json.load(f)
        with self.assertRaises(SystemExit) as wrong_task:
            checkpoint_from_onnx(path, "hand_classifier")
        self.assertIn("expected 'hand_classifier'", str(wrong_task.exception))
        # Another architecture in the sidecar: the graph's weights do not fit it.
        with open(sidecar_path, "w", encoding="utf-8") as f:
            json.dump(dict(sidecar, architecture=dict(LOCATOR, stem_channels=[4, 6])), f)
        with self.assertRaises(SystemExit) as other_architecture:
            checkpoint_from_onnx(path, "hand_locator")
        self.assertIn("does not fit", str(other_architecture.exception))
        # A flipped byte in the ONNX.
        with open(sidecar_path, "w", encoding="utf-8") as f:
            json.dump(sidecar, f)
        with open(path, "rb") as f:
            data = bytearray(f.read())
        data[len(data) // 2] ^= 0xFF
        with open(path, "wb") as f:
            f.write(bytes(data))
        with self.assertRaises(SystemExit) as corrupt:
            checkpoint_from_onnx(path, "hand_locator")
        self.assertIn("sha256", str(corrupt.exception))
        os.remove(sidecar_path)
        with self.assertRaises(SystemExit) as no_sidecar:
            checkpoint_from_onnx(path, "hand_locator")
        self.assertIn("sidecar", str(no_sidecar.exception))
        with self.assertRaises(SystemExit) as missing:
            checkpoint_from_onnx(os.path.join(self.dir, "absent.onnx"), "hand_locator")
        self.assertIn("not found", str(missing.exception))

    def test_weights_loaded_into_the_wrong_layers_are_caught_by_the_opencv_check(self):
        """Conv weights have no names after the fold and load by call order. Were that order wrong for
        two layers of one shape (stem 8 -> 8, twice), every shape would fit; the comparison of the
        rebuilt net with OpenCV's run of the ONNX is what refuses it."""
        from training.urgr_train import onnx_import
        path = self.export("hand_locator", with_batchnorm_statistics(build_hand_locator(**LOCATOR)))
        call_order = onnx_import._modules_in_call_order

        def swapped(net, task):
            order = call_order(net, task)
            a, b = [i for i, m in enumerate(order)
                    if isinstance(m, torch.nn.Conv2d) and tuple(m.weight.shape) == (8, 8, 3, 3)][:2]
            order[a], order[b] = order[b], order[a]
            return order
        with unittest.mock.patch.object(onnx_import, "_modules_in_call_order", swapped):
            with self.assertRaises(SystemExit) as refused:
                checkpoint_from_onnx(path, "hand_locator")
        self.assertIn("differs from OpenCV", str(refused.exception))


if __name__ == "__main__":
    unittest.main()
