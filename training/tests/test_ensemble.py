"""Locator ensembles (hand_models.LocatorEnsemble, ensemble_locators.py): the ensemble's outputs are
its members' (heat map by the given weights, features side by side, guess = the mean of the members'
guesses), a late-fused classifier's person head on it is that mean guess, bad configurations are
refused, and the ensemble survives export to ONNX and import back (what the runtime and evaluate.py
read)."""
import os
import unittest

import torch

HERE = os.path.dirname(os.path.abspath(__file__))
from locator_scripts import LocatorScriptCase
from test_export_hand import CLASSIFIER, LOCATOR, with_batchnorm_statistics
from training.urgr_train.hand_models import LocatorEnsemble, build_hand_classifier, build_hand_locator
from training.urgr_train.hand_stage import load_hand_checkpoint, run_locator
from training import ensemble_locators
from training import export_onnx
from training import train_hand

WIDE = dict(LOCATOR, deep_channels=[12, 20])  # a member of another width, as in the shipped ensemble


def member(seed, config=LOCATOR):
    torch.manual_seed(seed)
    return with_batchnorm_statistics(build_hand_locator(**config), seed=seed)


def crops(seed=0, n=3):
    generator = torch.Generator().manual_seed(100 + seed)
    return torch.rand(n, 3, LOCATOR["image_size"], LOCATOR["image_size"], generator=generator) * 2 - 1


def joined(a, b, weights):
    net = LocatorEnsemble([a, b], weights).eval()
    net.set_mean_guess()
    return net


class LocatorEnsembleTest(unittest.TestCase):
    def test_outputs_are_the_members_heat_map_features_and_mean_guess(self):
        a, b = member(1), member(2, WIDE)
        x = crops()
        with torch.no_grad():
            (ha, ga, fa), (hb, gb, fb) = a(x), b(x)
            heat, guess, features = joined(a, b, [1.0, 0.0])(x)
            mean_heat = joined(a, b, [0.5, 0.5])(x)[0]
        torch.testing.assert_close(heat, ha)
        torch.testing.assert_close(mean_heat, (ha + hb) / 2)
        torch.testing.assert_close(features, torch.cat([fa, fb], 1))
        torch.testing.assert_close(guess, (ga + gb) / 2, atol=1e-5, rtol=1e-5)
        self.assertEqual(joined(a, b, [1, 0]).feature_size, LOCATOR["deep_channels"][1] + WIDE["deep_channels"][1])
        # Not either member's guess: the test would pass for a cls that copied one member.
        self.assertGreater((guess - ga).abs().max().item(), 1e-3)

    def test_the_mirror_read_of_the_ensemble_is_the_mean_of_its_members_mirror_reads(self):
        a, b = member(1), member(2, WIDE)
        x = crops(1)
        net = joined(a, b, [1.0, 0.0])
        heat, guess, features = run_locator(net, x, mirror_average=True)
        ha, ga, fa = run_locator(a, x, mirror_average=True)
        _, gb, fb = run_locator(b, x, mirror_average=True)
        torch.testing.assert_close(heat, ha)
        torch.testing.assert_close(features, torch.cat([fa, fb], 1))
        torch.testing.assert_close(guess, (ga + gb) / 2, atol=1e-5, rtol=1e-5)

    def test_a_late_classifier_fused_on_it_starts_at_the_mean_guess(self):
        a, b = member(1), member(2, WIDE)
        net = joined(a, b, [1.0, 0.0])
        classifier = build_hand_classifier(**dict(CLASSIFIER, features=net.feature_size, fusion="late",
                                                  aux_head=True)).eval()
        classifier.init_person_head(net)
        with torch.no_grad():
            classifier.hand_head.weight.zero_()
            classifier.hand_head.bias.zero_()
            _, guess, features = net(crops(2))
            hand = torch.rand(3, 3, CLASSIFIER["image_size"], CLASSIFIER["image_size"])
            torch.testing.assert_close(classifier(hand, features), guess)

    def test_bad_configurations_are_refused(self):
        a, b = member(1), member(2)
        with self.assertRaisesRegex(ValueError, "at least two"):
            LocatorEnsemble([a], [1.0])
        with self.assertRaisesRegex(ValueError, "heatmap_weights for"):
            LocatorEnsemble([a, b], [1.0])
        with self.assertRaisesRegex(ValueError, "not all 0"):
            LocatorEnsemble([a, b], [0.0, 0.0])
        with self.assertRaisesRegex(ValueError, "not all 0"):
            LocatorEnsemble([a, b], [1.0, -0.5])
        with self.assertRaisesRegex(ValueError, "input size or grid"):
            LocatorEnsemble([a, member(3, dict(LOCATOR, image_size=48))], [1.0, 0.0])
        config = {"members": [LOCATOR, WIDE], "heatmap_weights": [0.0, 1.0]}
        self.assertIsInstance(build_hand_locator(**config), LocatorEnsemble)


class EnsembleScriptTest(LocatorScriptCase):
    PREFIX = "urgr_ensemble_test_"
    DATA_SEED = 5

    def test_writes_an_ensemble_that_exports_and_imports_as_itself(self):
        paths = [self.checkpoint("a", member(1)), self.checkpoint("b", member(2, WIDE), WIDE)]
        out = os.path.join(self.dir, "ensemble")
        ensemble_locators.main(["--locators", *paths, "--heatmap-weights", "1,0", "--out", out, "--data", self.data,
                                "--mirror-average"])
        checkpoint = os.path.join(out, "best.pt")
        net, state = load_hand_checkpoint(checkpoint, "hand_locator")
        want = joined(member(1), member(2, WIDE), [1.0, 0.0])
        x = crops(3)
        with torch.no_grad():
            for got, expected in zip(net(x), want(x)):
                torch.testing.assert_close(got, expected)
        self.assertEqual(state["config"], {"members": [LOCATOR, WIDE], "heatmap_weights": [1.0, 0.0]})
        self.assertEqual([m["checkpoint"] for m in state["ensemble"]["members"]], [os.path.abspath(p) for p in paths])
        self.assertIn("person_crop_accuracy", state["val"])
        self.assertIn("person_crop_accuracy", state["ensemble"]["members"][1]["val"])

        # Exported (OpenCV parity is checked by the export) and read back from the ONNX, as evaluate.py does.
        models = os.path.join(self.dir, "models")
        export_onnx.main(["--checkpoint", checkpoint, "--out-dir", models, "--fixture-dir", ""])
        imported, imported_state = load_hand_checkpoint(os.path.join(models, "hand_locator.onnx"), "hand_locator")
        self.assertIsInstance(imported, LocatorEnsemble)
        self.assertEqual(imported_state["config"], state["config"])
        with torch.no_grad():
            for got, expected in zip(imported(x), want(x)):
                torch.testing.assert_close(got, expected, atol=1e-4, rtol=0)

    def test_a_member_comes_out_of_an_ensemble_as_the_locator_it_was(self):
        """train_hand.py --init-from ENSEMBLE --init-member K: the member's trunk and features are its own,
        its guess the one the ensemble's mean guess was made of (up to a per-class constant: only the
        mean bias is stored); from the exported ensemble, a member whose heat map it does not read has a
        fresh head (the export drops it)."""
        a, b = member(1), member(2, WIDE)
        paths = [self.checkpoint("ma", a), self.checkpoint("mb", b, WIDE)]
        out = os.path.join(self.dir, "split")
        ensemble_locators.main(["--locators", *paths, "--heatmap-weights", "1,0", "--out", out, "--data", self.data])
        checkpoint = os.path.join(out, "best.pt")
        models = os.path.join(self.dir, "split_models")
        export_onnx.main(["--checkpoint", checkpoint, "--out-dir", models, "--fixture-dir", ""])
        exported = os.path.join(models, "hand_locator.onnx")
        x = crops(4, n=5)
        for source, tolerance in ((checkpoint, 1e-5), (exported, 1e-4)):
            for k, (want_net, config) in enumerate([(a, LOCATOR), (b, WIDE)]):
                net = build_hand_locator(**config).eval()
                state = train_hand.warm_start(net, source, "hand_locator", config, member=k)
                self.assertEqual(state["ensemble_member"]["member"], k)
                with torch.no_grad():
                    (heat, guess, features), (want_heat, want_guess, want_features) = net(x), want_net.eval()(x)
                torch.testing.assert_close(features, want_features, atol=tolerance, rtol=0)
                offset = guess - want_guess  # the same for every crop: weights right, bias the mean one
                torch.testing.assert_close(offset, offset[:1].expand_as(offset), atol=tolerance, rtol=0)
                if k == 0 or source == checkpoint:
                    torch.testing.assert_close(heat, want_heat, atol=tolerance, rtol=0)
                else:
                    self.assertGreater((heat - want_heat).abs().max().item(), 1e-3)
        with self.assertRaisesRegex(SystemExit, "has 2 members"):
            train_hand.warm_start(build_hand_locator(**WIDE), checkpoint, "hand_locator", WIDE, member=2)
        with self.assertRaisesRegex(SystemExit, "differs"):
            train_hand.warm_start(build_hand_locator(**LOCATOR), checkpoint, "hand_locator", LOCATOR, member=1)
        with self.assertRaisesRegex(SystemExit, "not an ensemble"):
            train_hand.warm_start(build_hand_locator(**LOCATOR), paths[0], "hand_locator", LOCATOR, member=0)

    def test_members_behind_an_sr_front_or_ensembles_are_refused(self):
        plain = self.checkpoint("plain", member(1))
        behind = self.checkpoint("behind", member(2), sr_front={"model": "bicubic"})
        with self.assertRaisesRegex(SystemExit, "SR front"):
            ensemble_locators.main(["--locators", plain, behind, "--out", os.path.join(self.dir, "refused")])
        out = os.path.join(self.dir, "inner")
        ensemble_locators.main(["--locators", plain, self.checkpoint("c", member(3)), "--out", out])
        with self.assertRaisesRegex(SystemExit, "itself an ensemble"):
            ensemble_locators.main(["--locators", plain, os.path.join(out, "best.pt"),
                                    "--out", os.path.join(self.dir, "refused2")])
        with self.assertRaisesRegex(SystemExit, "not all 0"):
            ensemble_locators.main(["--locators", plain, plain, "--heatmap-weights", "0,0",
                                    "--out", os.path.join(self.dir, "refused3")])
        self.assertFalse(os.path.exists(os.path.join(self.dir, "refused", "best.pt")))



class DistillationTest(LocatorScriptCase):
    """train_hand.py --teacher: one locator learns the ensemble's guess."""
    PREFIX = "urgr_distill_test_"
    DATA_SEED = 6

    def test_the_loss_is_hintons_soft_target_loss(self):
        teacher = torch.tensor([[2.0, 0.0, -1.0, 0.5, 0.0, 0.0], [0.0, 3.0, 0.0, 0.0, -2.0, 1.0]])
        self.assertAlmostEqual(train_hand.distillation_loss(teacher.clone(), teacher, 2.0).item(), 0.0, places=6)
        student = torch.zeros_like(teacher, requires_grad=True)
        loss = train_hand.distillation_loss(student, teacher, 2.0)
        p, q = torch.softmax(teacher / 2, 1), torch.softmax(student.detach() / 2, 1)
        self.assertAlmostEqual(loss.item(), 4.0 * (p * (p / q).log()).sum(1).mean().item(), places=5)
        loss.backward()
        with torch.no_grad():  # a step down the gradient moves the student toward the teacher
            closer = train_hand.distillation_loss(student - 0.5 * student.grad, teacher, 2.0)
        self.assertLess(closer.item(), loss.item())

    def train(self, name, extra):
        out = os.path.join(self.dir, name)
        train_hand.main(["--stage", "locator", "--out", out, "--data", self.data, "--cache",
                         os.path.join(self.dir, "cache"), "--max-steps", "3", "--batch-size", "4", "--no-progress",
                         "--threads", "1", "--warmup-steps", "1", "--lr", "0.01", "--locator-size", "32",
                         "--stem-channels", "4,8", "--deep-channels", "8,12", "--seed", "3"] + extra)
        return torch.load(os.path.join(out, "best.pt"), map_location="cpu")

    def test_the_teacher_changes_what_is_learned_and_is_recorded(self):
        paths = [self.checkpoint("a", member(1)), self.checkpoint("b", member(2, WIDE), WIDE)]
        ensemble_locators.main(["--locators", *paths, "--heatmap-weights", "1,0", "--out", os.path.join(self.dir, "t")])
        teacher = os.path.join(self.dir, "t", "best.pt")
        plain, again = self.train("plain", []), self.train("again", [])
        taught = self.train("taught", ["--teacher", teacher, "--distill-weight", "5"])
        weight = "cls.weight"
        torch.testing.assert_close(plain["model"][weight], again["model"][weight])  # the runs are repeatable
        self.assertGreater((taught["model"][weight] - plain["model"][weight]).abs().max().item(), 1e-4)
        self.assertIsNone(plain["teacher"])
        self.assertEqual(taught["teacher"]["checkpoint"], os.path.abspath(teacher))
        self.assertEqual((taught["teacher"]["weight"], taught["teacher"]["temperature"]), (5.0, 2.0))

    def test_a_teacher_of_another_input_size_is_refused(self):
        other = self.checkpoint("big", member(4, dict(LOCATOR, image_size=48)), dict(LOCATOR, image_size=48))
        with self.assertRaisesRegex(SystemExit, "input 48 px"):
            self.train("refused", ["--teacher", other])


if __name__ == "__main__":
    unittest.main()
