"""Weight soups of hand locators (urgr_train/soup.py, soup_locator.py): folding keeps the eval-mode
function, the soup is the mean of the folded weights (so a soup of a net and an imported export of
it is that net), mismatched ingredients are refused, and --greedy keeps only ingredients that do not
lower the validation guess."""
import os
import unittest
import unittest.mock

import torch

HERE = os.path.dirname(os.path.abspath(__file__))
from locator_scripts import LocatorScriptCase
from test_export_hand import LOCATOR, with_batchnorm_statistics
from training.urgr_train.hand_models import batchnorm_after, build_hand_locator
from training.urgr_train.hand_stage import load_hand_checkpoint
from training.urgr_train.soup import average_state, fold_batchnorm
from training import soup_locator


def locator(seed):
    torch.manual_seed(seed)
    return with_batchnorm_statistics(build_hand_locator(**LOCATOR), seed=seed)


def outputs(net, seed=0):
    torch.manual_seed(100 + seed)
    x = torch.randn(3, 3, LOCATOR["image_size"], LOCATOR["image_size"])
    with torch.no_grad():
        return net.eval()(x)


def first_conv_weight(net):
    conv = next(iter(batchnorm_after(net)))
    return conv.weight.detach().clone()


class FoldTest(unittest.TestCase):
    def test_folding_keeps_the_eval_function_and_leaves_identity_batchnorms(self):
        net = locator(1)
        before = outputs(net)
        fold_batchnorm(net)
        for got, want in zip(outputs(net), before):
            torch.testing.assert_close(got, want, atol=1e-5, rtol=1e-5)
        for bn in batchnorm_after(net).values():
            torch.testing.assert_close(bn.running_mean, torch.zeros_like(bn.running_mean))
            torch.testing.assert_close(bn.weight, torch.ones_like(bn.weight))

    def test_the_soup_is_the_mean_of_the_folded_weights(self):
        a, b = locator(1), locator(2)
        fa, fb = first_conv_weight(fold_batchnorm(locator(1))), first_conv_weight(fold_batchnorm(locator(2)))
        soup = build_hand_locator(**LOCATOR)
        soup.load_state_dict(average_state([a, b]))
        torch.testing.assert_close(first_conv_weight(soup), (fa + fb) / 2)
        # Not the output of either net, nor the mean of the unfolded weights (that is another function).
        raw = build_hand_locator(**LOCATOR)
        sa, sb = locator(1).state_dict(), locator(2).state_dict()
        raw.load_state_dict({k: (sa[k] + sb[k]) / 2 if sa[k].is_floating_point() else sa[k] for k in sa})
        self.assertGreater((outputs(soup)[1] - outputs(raw)[1]).abs().max().item(), 1e-3)
        self.assertGreater((outputs(soup)[1] - outputs(locator(1))[1]).abs().max().item(), 1e-3)

    def test_a_soup_of_two_forms_of_one_net_is_that_net(self):
        # The same function with measured statistics and folded: the soup must not change it.
        soup = build_hand_locator(**LOCATOR)
        soup.load_state_dict(average_state([locator(3), fold_batchnorm(locator(3))]))
        for got, want in zip(outputs(soup), outputs(locator(3))):
            torch.testing.assert_close(got, want, atol=1e-5, rtol=1e-5)

    def test_other_architectures_are_refused(self):
        other = build_hand_locator(**dict(LOCATOR, deep_channels=[8, 16]))
        with self.assertRaises(ValueError):
            average_state([locator(1), other])


class SoupLocatorScriptTest(LocatorScriptCase):
    PREFIX = "urgr_soup_test_"

    def test_writes_a_locator_checkpoint_of_the_uniform_soup(self):
        paths = [self.checkpoint("a", locator(1)), self.checkpoint("b", locator(2))]
        out = os.path.join(self.dir, "uniform")
        soup_locator.main(["--checkpoints", *paths, "--out", out, "--data", self.data, "--mirror-average"])
        net, state = load_hand_checkpoint(os.path.join(out, "best.pt"), "hand_locator")
        want = build_hand_locator(**LOCATOR)
        want.load_state_dict(average_state([locator(1), locator(2)]))
        for got, expected in zip(outputs(net), outputs(want)):
            torch.testing.assert_close(got, expected)
        self.assertEqual(state["soup"]["rule"], "uniform")
        self.assertEqual([i["checkpoint"] for i in state["soup"]["ingredients"]], [os.path.abspath(p) for p in paths])
        self.assertNotIn("optimiser", state, "a soup has no optimiser state to resume")
        self.assertTrue(state["val"]["mirror_average"])
        self.assertEqual(state["val"]["split"], "val")

    def test_refuses_ingredients_of_another_architecture_or_sr_front(self):
        a = self.checkpoint("a2", locator(1))
        other_config = dict(LOCATOR, deep_channels=[8, 16])
        b = self.checkpoint("wide", build_hand_locator(**other_config), config=other_config)
        c = self.checkpoint("behind_hqnet", locator(2), sr_front={"model": "hqnet"})
        for other in (b, c):
            with self.assertRaises(SystemExit):
                soup_locator.main(["--checkpoints", a, other, "--out", os.path.join(self.dir, "refused")])
        self.assertFalse(os.path.exists(os.path.join(self.dir, "refused", "best.pt")))

    def test_greedy_keeps_only_ingredients_that_do_not_lower_the_val_guess(self):
        paths = [self.checkpoint(n, locator(i)) for i, n in enumerate(["g0", "g1", "g2", "g3"])]
        # Val guesses scripted per set of ingredients: g2 alone is best; adding g0 helps, g3 hurts,
        # g1 (tied with the soup so far) is kept.
        alone = {"g0": 0.60, "g1": 0.55, "g2": 0.70, "g3": 0.58}
        soups = {("g0", "g2"): 0.72, ("g0", "g2", "g3"): 0.69, ("g0", "g1", "g2"): 0.72}
        name_of = {}

        def fake_soup(chosen):
            net = build_hand_locator(**LOCATOR)
            name_of[id(net)] = tuple(sorted(os.path.basename(p)[:-3] for p, _, _ in chosen))
            return net

        def fake_validate(net, _val_set, _args):
            names = name_of.get(id(net))
            if names is None:  # an ingredient itself
                names = next((n,) for n, p in zip(alone, paths) if net is loaded[p])
            acc = alone[names[0]] if len(names) == 1 else soups[names]
            return {"loss": 1.0, "metric": 0.5, "person_crop_accuracy": acc, "mirror_average": False, "split": "val"}

        real_load = soup_locator.load_ingredients
        loaded = {}

        def remember(paths_):
            ingredients = real_load(paths_)
            loaded.update({p: net for p, net, _ in ingredients})
            return ingredients

        out = os.path.join(self.dir, "greedy")
        with unittest.mock.patch.object(soup_locator, "soup_of", fake_soup), \
                unittest.mock.patch.object(soup_locator, "validate", fake_validate), \
                unittest.mock.patch.object(soup_locator, "load_ingredients", remember):
            soup_locator.main(["--checkpoints", *paths, "--out", out, "--data", self.data, "--greedy"])
        state = torch.load(os.path.join(out, "best.pt"))
        kept = [os.path.basename(i["checkpoint"]) for i in state["soup"]["ingredients"]]
        self.assertEqual(kept, ["g2.pt", "g0.pt", "g1.pt"])
        self.assertEqual([os.path.basename(p) for p in state["soup"]["left_out"]], ["g3.pt"])
        self.assertEqual(state["soup"]["rule"], "greedy")

    def test_greedy_needs_the_val_split(self):
        with self.assertRaises(SystemExit):
            soup_locator.main(["--checkpoints", "a.pt", "b.pt", "--out", self.dir, "--greedy"])


if __name__ == "__main__":
    unittest.main()
