"""refit_fusion.py: the two linear heads of a late-fusion hand classifier refitted on a fit split,
pulled toward the given weights; the nets, the hand crop rule and the locator pair stay as they are."""
import json
import os
import unittest

import torch
import torch.nn.functional as F

HERE = os.path.dirname(os.path.abspath(__file__))
from test_hand import tiny_hand_set


class RefitFusionTest(unittest.TestCase):

    def setUp(self):
        from training import fuse_hand
        from training import train_hand
        self.folder, self.data, runs, self.cache = tiny_hand_set(self, "urgr_refit_fusion_", 11)
        common = ["--data", self.data, "--cache", self.cache, "--max-steps", "3", "--batch-size", "4",
                  "--no-progress", "--threads", "1", "--warmup-steps", "1"]
        train_hand.main(["--stage", "locator", "--out", os.path.join(runs, "loc"), "--locator-size", "32",
                         "--stem-channels", "4,8", "--deep-channels", "8,8"] + common)
        self.locator_path = os.path.join(runs, "loc", "best.pt")
        self.hand_args = ["--stage", "classifier", "--locator", self.locator_path, "--hand-size", "16",
                          "--hand-channels", "4,4,8,8", "--hidden", "8", "--hand-side", "0.45", "--centre-window", "1"]
        train_hand.main(self.hand_args + ["--out", os.path.join(runs, "hand"), "--fusion", "concat", "--aux-weight", "1",
                                          "--feature-drop", "1"] + common)
        self.common = common
        self.runs = runs
        self.fused_path = os.path.join(runs, "fused", "best.pt")
        fuse_hand.main(["--hand", os.path.join(runs, "hand", "best.pt"), "--locator", self.locator_path,
                        "--data", self.data, "--cache", self.cache, "--weights", "0.5", "--mirror-average",
                        "--out", os.path.join(runs, "fused")])

    def refit(self, name, l2):
        from training import refit_fusion
        out = os.path.join(self.runs, name)
        refit_fusion.main(["--locator", self.locator_path, "--classifier", self.fused_path, "--data", self.data,
                           "--cache", self.cache, "--fit-split", "train", "--val-split", "val", "--l2", l2,
                           "--threads", "1", "--out", out])
        return os.path.join(out, "best.pt")

    def inputs(self, classifier, split):
        from training import refit_fusion
        from training.urgr_train.hand_stage import classifier_dataset, load_hand_checkpoint
        locator, _ = load_hand_checkpoint(self.locator_path, "hand_locator")
        dataset, _ = classifier_dataset(self.data, split, locator, 16, 0.45, 6.5, self.cache, window_radius=1,
                                        mirror_average=True)
        return refit_fusion.inputs_of(classifier, dataset), dataset

    def test_the_refit_lowers_the_fit_loss_and_keeps_the_nets_and_the_pair(self):
        from training.urgr_train.engine import validation_loader
        from training.urgr_train.hand_stage import check_locator_pair, load_hand_checkpoint
        given, given_state = load_hand_checkpoint(self.fused_path, "hand_classifier")
        path = self.refit("loose", "1e-6")
        refitted, state = load_hand_checkpoint(path, "hand_classifier")
        (z, labels), fit_set = self.inputs(given, "train")

        def fit_loss(net):
            with torch.no_grad():
                return float(F.cross_entropy(torch.cat([net(b["hand"], b["features"]) for b in
                                                        validation_loader(fit_set, 8, 0)]), labels))
        self.assertLess(fit_loss(refitted), fit_loss(given) - 1e-3, "a loose pull lets the fit lower the fit loss")
        # Only the heads changed: the hand trunk (and so the pooled hand features) is the given one.
        for key, value in given.state_dict().items():
            if not key.startswith(("person_head", "hand_head")):
                torch.testing.assert_close(refitted.state_dict()[key], value, msg=key)
        self.assertEqual(state["hand_crop"], given_state["hand_crop"])
        self.assertEqual(state["config"], given_state["config"])
        locator, _ = load_hand_checkpoint(self.locator_path, "hand_locator")
        self.assertTrue(check_locator_pair(locator, state, self.locator_path, path), "the pair's probe travels")
        # The recorded val metric is the written net's, and refit.json holds every l2's row.
        (z_val, y_val), val_set = self.inputs(refitted, "val")
        with torch.no_grad():
            logits = torch.cat([refitted(b["hand"], b["features"]) for b in validation_loader(val_set, 8, 0)])
        self.assertAlmostEqual(state["val"]["metric"], float((logits.argmax(1) == y_val).float().mean()), places=6)
        with open(os.path.join(os.path.dirname(path), "refit.json")) as f:
            report = json.load(f)
        self.assertEqual(set(report["by_l2"]), {"1e-06"})
        self.assertEqual(report["fit_records"], len(fit_set))

    def test_a_strong_pull_keeps_the_given_weights_and_the_export_reads_back(self):
        from training import export_onnx
        from training.urgr_train.hand_stage import load_hand_checkpoint
        given, _ = load_hand_checkpoint(self.fused_path, "hand_classifier")
        path = self.refit("tight", "1e6")
        refitted, state = load_hand_checkpoint(path, "hand_classifier")
        (z, _), _ = self.inputs(given, "val")
        with torch.no_grad():
            features = given.person_head.weight.shape[1]
            hand = z[:, features:].float()
            before = given.person_head(z[:, :features].float()) + given.hand_head(hand)
            after = refitted.person_head(z[:, :features].float()) + refitted.hand_head(hand)
        torch.testing.assert_close(after, before, atol=1e-3, rtol=1e-3)
        self.assertAlmostEqual(state["refit"]["as_given"]["val_accuracy"], state["val"]["metric"], places=6)
        out = os.path.join(self.folder, "models")
        export_onnx.main(["--checkpoint", path, "--out-dir", out, "--fixture-dir", ""])
        with open(os.path.join(out, "hand_classifier.json")) as f:
            sidecar = json.load(f)
        self.assertIs(sidecar["hand_crop"]["locator_mirror_average"], True)
        self.assertIn("locator_probe", sidecar["inputs"]["person_features"])
        self.assertEqual(sidecar["training"]["refit"]["l2"], 1e6)

    def test_records_without_hand_boxes_are_enough(self):
        """A lab's recordings may have no hand boxes: the refit reads hand crops where the locator
        puts the hand, as the runtime does, so it needs none."""
        import shutil
        from training import refit_fusion
        bare = os.path.join(self.folder, "bare")
        shutil.copytree(self.data, bare)
        path = os.path.join(bare, "labels.jsonl")
        with open(path) as f:
            records = [json.loads(line) for line in f]
        for record in records:
            record.pop("hand_box", None)
        with open(path, "w") as f:
            f.writelines(json.dumps(r) + "\n" for r in records)
        out = os.path.join(self.runs, "bare")
        refit_fusion.main(["--locator", self.locator_path, "--classifier", self.fused_path, "--data", bare,
                           "--cache", os.path.join(self.folder, "bare_cache"), "--l2", "0.01", "--threads", "1",
                           "--out", out])
        with open(os.path.join(out, "refit.json")) as f:
            self.assertEqual(json.load(f)["fit_records"], sum(r["split"] == "train" for r in records))

    def test_a_classifier_without_late_fusion_is_refused(self):
        from training import refit_fusion
        with self.assertRaises(SystemExit) as refused:
            refit_fusion.main(["--locator", self.locator_path, "--classifier", os.path.join(self.runs, "hand", "best.pt"),
                               "--data", self.data, "--cache", self.cache, "--out", os.path.join(self.runs, "bad")])
        self.assertIn("not a late-fusion classifier", str(refused.exception))


if __name__ == "__main__":
    unittest.main()
