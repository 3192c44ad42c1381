"""The hand stage's data path: the hand crop rule (rounding, edge replication, regions of the frame),
the heat-map target and its arg-max read-back, cached hand crops equal to crops of the image files,
and a locator -> classifier training round on a tiny set."""
import json
import math
import os
import shutil
import tempfile
import unittest
import unittest.mock

import numpy as np
import torch
import torch.nn.functional as F

HERE = os.path.dirname(os.path.abspath(__file__))
from tiny_dataset import FRAME_W, generate
from training.urgr_train.crop import crop_hand, hand_rect, round_half_up
from training.urgr_train.hand_dataset import (HandClassifierDataset, HandLocatorDataset, centre_rule, heat_argmax_point,
                                     heat_peak_point, heat_target, mirror_average_of, mirror_heatmap,
                                     window_radius_of)
from training.urgr_train.hand_models import build_hand_classifier, build_hand_locator
from training.urgr_train import GESTURES
from training.urgr_train.hand_stage import hit_rate, load_hand_checkpoint, locate, run_locator
from training.urgr_train.sr import hqnet_front


def add_hand_boxes(folder):
    """Gives every gesture record a hand box in the top-right quarter of its person box."""
    path = os.path.join(folder, "labels.jsonl")
    with open(path, encoding="utf-8") as f:
        records = [json.loads(line) for line in f]
    with open(path, "w", encoding="utf-8") as f:
        for r in records:
            x, y, w, h = r["person_box"]
            r["hand_box"] = None if r["gesture"] == "none" else [x + 0.6 * w, y + 0.1 * h, 0.25 * w, 0.25 * h]
            f.write(json.dumps(r) + "\n")


class HandCropRuleTest(unittest.TestCase):
    def test_rect_rounds_half_up_and_scales_with_the_box(self):
        self.assertEqual(round_half_up(2.5), 3)
        self.assertEqual(round_half_up(-2.5), -2)
        self.assertEqual(round_half_up(4.5), 5)  # Python's round() gives 4 (half to even); C++ floor(v + 0.5) 5
        self.assertEqual(hand_rect((50.0, 40.0), 100.0, 0.28), (36, 26, 28, 28))
        self.assertEqual(hand_rect((50.2, 40.7), 10.0, 0.28), (49, 39, 3, 3))
        self.assertEqual(hand_rect((0.0, 0.0), 1.0, 0.28)[2], 1)  # never an empty square
        with self.assertRaises(ValueError):
            hand_rect((float("nan"), 1.0), 100.0, 0.28)

    def test_inside_the_frame_it_is_a_plain_crop(self):
        frame = np.random.default_rng(0).integers(0, 255, (120, 160, 3), dtype=np.uint8)
        got = crop_hand(frame, (30, 20, 64, 64), 64)
        np.testing.assert_array_equal(got, frame[20:84, 30:94])

    def test_past_the_edge_the_edge_pixels_repeat(self):
        frame = np.random.default_rng(1).integers(0, 255, (120, 160, 3), dtype=np.uint8)
        got = crop_hand(frame, (-5, 110, 20, 20), 20)
        np.testing.assert_array_equal(got[0:10, 5:], frame[110:120, 0:15])
        np.testing.assert_array_equal(got[19, 0], frame[119, 0])     # corner past both edges
        np.testing.assert_array_equal(got[19, 10], frame[119, 5])    # below the bottom edge
        np.testing.assert_array_equal(got[3, 2], frame[113, 0])      # left of the left edge
        with self.assertRaises(ValueError):
            crop_hand(frame, (200, 10, 20, 20), 20)

    def test_a_region_of_the_frame_gives_the_same_crop(self):
        frame = np.random.default_rng(2).integers(0, 255, (120, 160, 3), dtype=np.uint8)
        for rect in [(-7, -3, 30, 30), (100, 90, 40, 40), (10, 10, 9, 9)]:
            whole = crop_hand(frame, rect, 16)
            x0, y0 = max(0, rect[0]) , max(0, rect[1])
            region = frame[y0:, x0:]
            np.testing.assert_array_equal(crop_hand(region, rect, 16, (x0, y0), (160, 120)), whole)


class HeatTargetTest(unittest.TestCase):
    def test_peak_at_the_hand_and_read_back_within_half_a_cell(self):
        rect = (10, 20, 96, 144)
        for centre in [(30.0, 50.0), (100.0, 150.0), (11.0, 163.0)]:
            target, has = heat_target(centre, rect, 24, flip=False)
            self.assertTrue(has)
            self.assertAlmostEqual(float(target.sum()), 1.0, places=5)
            x, y = heat_argmax_point(target, rect, 24)
            self.assertLessEqual(abs(x - centre[0]), 0.5 * 96 / 24 + 1e-6)
            self.assertLessEqual(abs(y - centre[1]), 0.5 * 144 / 24 + 1e-6)

    def test_flip_mirrors_the_target_and_none_or_outside_has_none(self):
        rect = (0, 0, 96, 96)
        plain, _ = heat_target((20.0, 30.0), rect, 24, flip=False)
        flipped, _ = heat_target((20.0, 30.0), rect, 24, flip=True)
        torch.testing.assert_close(flipped.view(24, 24), plain.view(24, 24).flip(1))
        self.assertFalse(heat_target(None, rect, 24, False)[1])
        self.assertFalse(heat_target((120.0, 30.0), rect, 24, False)[1])


class HeatPeakPointTest(unittest.TestCase):
    """The window-mean centre (C++ urgr::heatPeakPoint has the same cases in test_hand_stage.cpp)."""

    def test_radius_zero_is_the_arg_max_cell_centre(self):
        heat = torch.zeros(25)
        heat[7] = heat[11] = 2.0  # equal maxima: the first
        self.assertEqual(heat_peak_point(heat, (0, 0, 50, 100), 5, 0), (25.0, 30.0))
        self.assertEqual(heat_peak_point(heat, (0, 0, 50, 100), 5, 0), heat_argmax_point(heat, (0, 0, 50, 100), 5))

    def test_window_mean_between_two_equal_cells_and_clipped_at_the_edge(self):
        heat = torch.full((25,), -30.0)
        heat[2 * 5 + 1] = heat[2 * 5 + 2] = 4.0
        heat[0 * 5 + 4] = 3.9  # outside a radius-1 window
        x, y = heat_peak_point(heat, (0, 0, 50, 100), 5, 1)
        self.assertAlmostEqual(x, 20.0, places=9)
        self.assertAlmostEqual(y, 50.0, places=9)
        x_wide, y_wide = heat_peak_point(heat, (0, 0, 50, 100), 5, 3)
        self.assertGreater(x_wide, 20.5)
        self.assertLess(y_wide, 49.0)
        corner = torch.full((25,), -30.0)
        corner[0], corner[1] = 0.0, -math.log(3.0)
        x, y = heat_peak_point(corner, (10, 20, 50, 50), 5, 2)
        self.assertAlmostEqual(x, 10 + (0.5 + 1.5 / 3) / (4 / 3) * 10, places=5)
        self.assertAlmostEqual(y, 25.0, places=4)

    def test_a_blob_between_cells_is_found_finer_than_the_grid(self):
        rect = (0, 0, 96, 96)
        true = (41.3, 58.9)  # 4 px cells: 0.7 and 0.2 cells off the nearest cell centre
        target, _ = heat_target(true, rect, 24, flip=False)
        logits = torch.log(target.clamp_min(1e-30))
        argmax = heat_argmax_point(logits, rect, 24)
        refined = heat_peak_point(logits, rect, 24, 2)
        self.assertLess(math.dist(refined, true), 0.5 * math.dist(argmax, true))

    def test_centre_rule_round_trips_and_refuses_unknown_rules(self):
        for radius in (0, 1, 2):
            self.assertEqual(window_radius_of(centre_rule(radius)), radius)
        self.assertEqual(window_radius_of({}), 0, "older checkpoints: the arg-max cell")
        for bad in ({"centre": "soft_argmax"}, {"centre": "hand_locator_window_mean"},
                    {"centre": "hand_locator_window_mean", "window_radius": 0},
                    {"centre": "hand_locator_window_mean", "window_radius": True}):
            with self.assertRaises(ValueError):
                window_radius_of(bad)
        for bad in (-1, True):
            with self.assertRaises(ValueError):
                centre_rule(bad)


class MirrorReadTest(unittest.TestCase):
    """run_locator(mirror_average=True): the mean of the reads of the crop and of its mirror image,
    the mirror's heat map mirrored back (what urgr::HandLocator::locate does)."""

    def setUp(self):
        torch.manual_seed(3)
        self.net = build_hand_locator(image_size=32, stem_channels=(4, 8), deep_channels=(8, 8)).eval()

    def test_the_mirror_read_is_the_mean_of_both_reads(self):
        images = torch.randn(3, 3, 32, 32)
        with torch.no_grad():
            heat, guess, features = run_locator(self.net, images, mirror_average=True)
            h1, g1, f1 = self.net(images)
            h2, g2, f2 = self.net(torch.flip(images, [3]))
        g = self.net.grid
        for k in range(3):
            for row in range(g):
                for col in range(g):
                    want = (h1[k, row * g + col] + h2[k, row * g + (g - 1 - col)]) / 2
                    self.assertAlmostEqual(float(heat[k, row * g + col]), float(want), places=5)
        torch.testing.assert_close(features, (f1 + f2) / 2)
        torch.testing.assert_close(guess, (g1 + g2) / 2)
        with torch.no_grad():
            plain = run_locator(self.net, images)
        self.assertGreater(float((plain[2] - features).abs().max()), 1e-6, "not a no-op on asymmetric crops")

    def test_a_symmetric_crop_reads_the_same_either_way(self):
        half = torch.randn(1, 3, 32, 16)
        images = torch.cat([half, torch.flip(half, [3])], 3)
        with torch.no_grad():
            plain, mirrored = run_locator(self.net, images), run_locator(self.net, images, mirror_average=True)
        torch.testing.assert_close(mirrored[2], plain[2])
        # ... and its averaged heat map is itself symmetric.
        torch.testing.assert_close(mirrored[0], mirror_heatmap(mirrored[0], self.net.grid))

    def test_mirror_heatmap_swaps_columns_as_heat_target_flips(self):
        rect, grid = (0, 0, 96, 96), 24
        target, _ = heat_target((20.0, 50.0), rect, grid, flip=False)
        flipped, _ = heat_target((20.0, 50.0), rect, grid, flip=True)
        torch.testing.assert_close(mirror_heatmap(target.unsqueeze(0), grid)[0], flipped)

    def test_the_flag_is_read_as_a_boolean(self):
        self.assertFalse(mirror_average_of({}), "older checkpoints: the plain read")
        self.assertTrue(mirror_average_of({"locator_mirror_average": True}))
        for bad in ("yes", 1, None):
            with self.assertRaises(ValueError):
                mirror_average_of({"locator_mirror_average": bad})


class HandDatasetTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.folder = tempfile.mkdtemp(prefix="urgr_hand_data_")
        generate(cls.folder, per_class=4, seed=5)
        add_hand_boxes(cls.folder)
        cls.cache = tempfile.mkdtemp(prefix="urgr_hand_cache_")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.folder, ignore_errors=True)
        shutil.rmtree(cls.cache, ignore_errors=True)

    def test_cached_crops_equal_crops_of_the_image_files(self):
        for cache in (None, self.cache):
            person = HandLocatorDataset(self.folder, "train", 32, 8, augment=True, seed=3, cache_dir=cache)
            n = len(person)
            centres = np.array([[r["person_box"][0] + 5.0, r["person_box"][1] + 3.0] for r in person.records])
            hands = HandClassifierDataset(self.folder, "train", 16, 0.28, (centres, torch.zeros(n, 4)), augment=True,
                                          seed=3, cache_dir=cache)
            person.set_epoch(2)
            hands.set_epoch(2)
            items = [(person[i]["image"], person[i]["heat"], hands[i]["hand"]) for i in range(n)]
            if cache is None:
                plain = items
        for (a, b, c), (x, y, z) in zip(plain, items):
            torch.testing.assert_close(a, x)
            torch.testing.assert_close(b, y)
            torch.testing.assert_close(c, z)

    def test_a_labelled_hand_past_the_frame_edge_is_not_cropped(self):
        records = [dict(r) for r in HandLocatorDataset(self.folder, "train", 32, 8).records]
        for r in records:
            if r["hand_box"]:
                r["hand_box"] = [FRAME_W + 40.0, 10.0, 8.0, 8.0]  # an arm the frame cuts
        centres = np.array([[r["person_box"][0] + 2.0, r["person_box"][1] + 2.0] for r in records])
        hands = HandClassifierDataset(self.folder, "train", 16, 0.28, (centres, torch.zeros(len(records), 4)),
                                      augment=True, records=records, true_centre_fraction=1.0)
        for i in range(len(hands)):
            self.assertEqual(tuple(hands[i]["hand"].shape), (3, 16, 16))

    def test_a_locator_learns_where_the_hand_is_and_the_stage_runs_end_to_end(self):
        torch.manual_seed(0)
        data = HandLocatorDataset(self.folder, "train", 32, 8, augment=False, cache_dir=self.cache)
        net = build_hand_locator(image_size=32, stem_channels=[8, 8], deep_channels=[8, 8])
        # A generous hit radius (0.25 x 0.8 x box height): the 8-cell grid over these tiny crops is coarse.
        before = hit_rate(data.records, locate(net.eval(), data)[0], 0.8)
        opt = torch.optim.Adam(net.parameters(), 0.01)
        batch = next(iter(torch.utils.data.DataLoader(data, batch_size=len(data))))
        net.train()
        for _ in range(150):
            heat, logits, _ = net(batch["image"])
            has = batch["has_hand"]
            loss = -(batch["heat"][has] * torch.log_softmax(heat[has], 1)).sum(1).mean()
            opt.zero_grad(); loss.backward(); opt.step()
        centres, features, peaks, _ = locate(net.eval(), data)
        after = hit_rate(data.records, centres, 0.8)
        self.assertGreater(after, max(0.8, before))  # a fixed spot in every box: learnable, and learned
        hands = HandClassifierDataset(self.folder, "train", 16, 0.28, (centres.numpy(), features), cache_dir=self.cache)
        classifier = build_hand_classifier(image_size=16, channels=[4, 4, 8, 8], features=8, hidden=8).eval()
        item = hands[0]
        self.assertEqual(classifier(item["hand"][None], item["features"][None]).shape, (1, 6))
        self.assertTrue(torch.all((peaks > 0) & (peaks <= 1)))


    def test_an_sr_front_feeds_the_locator_and_hqnet_runs_only_on_small_boxes(self):
        from training.urgr_train.crop import box_diagonal
        from training.urgr_train.models import build_hqnet
        from training.urgr_train.preprocess import canny_edges, requantise, to_image
        torch.manual_seed(1)
        data = HandLocatorDataset(self.folder, "train", 32, 8, cache_dir=self.cache)
        net = build_hand_locator(image_size=32, stem_channels=[8, 8], deep_channels=[8, 8]).eval()
        plain = locate(net, data)
        blank = locate(net, data, enhance=lambda images, indices: torch.zeros_like(images))
        with torch.no_grad():
            _, blank_guess, _ = net(torch.zeros(1, 3, 32, 32))
        torch.testing.assert_close(blank[3], blank_guess.expand(len(data), -1))
        self.assertFalse(torch.allclose(plain[3], blank[3]))

        hqnet = build_hqnet(image_size=32, width=4, edge_width=4, latent=[8, 8, 16]).eval()
        torch.nn.init.normal_(hqnet.out.weight, std=0.5)  # an untrained HQ-Net is the identity
        diags = [box_diagonal(r["person_box"]) for r in data.records]
        max_diag = float(np.median(diags))  # some boxes below, some not
        front = hqnet_front(hqnet, data.records, max_diag)
        batch = next(iter(torch.utils.data.DataLoader(data, batch_size=len(data))))
        out = front(batch["image"], batch["index"])
        small = [d < max_diag for d in diags]
        self.assertTrue(any(small) and not all(small))
        for k, index in enumerate(batch["index"].tolist()):
            image = batch["image"][k]
            if small[index]:
                edges = torch.from_numpy(canny_edges(to_image(image)))[None, None]
                with torch.no_grad():
                    expected = requantise(hqnet(image[None], edges))[0]
                torch.testing.assert_close(out[k], expected)
                self.assertGreater(float((out[k] - image).abs().max()), 0.1)
            else:
                torch.testing.assert_close(out[k], image)  # a near user's crop is not touched


class TrainHandCommandTest(unittest.TestCase):
    """train_hand.py end to end on a tiny set: a locator, a sum-fusion classifier on it (a
    fusion the tool offers), warm starts of the locator and of the classifier. (The shipped recipe's hand-only
    net and fusion: FuseHandCommandTest.)"""

    def test_both_stages_train_and_a_warm_start_continues(self):
        from training import train_hand
        folder = tempfile.mkdtemp(prefix="urgr_train_hand_cmd_")
        self.addCleanup(shutil.rmtree, folder, ignore_errors=True)
        data, runs = os.path.join(folder, "data"), os.path.join(folder, "runs")
        generate(data, per_class=4, seed=7)
        add_hand_boxes(data)
        common = ["--data", data, "--cache", os.path.join(folder, "cache"), "--max-steps", "2", "--batch-size", "4",
                  "--no-progress", "--threads", "1", "--warmup-steps", "1"]
        small = ["--locator-size", "32", "--stem-channels", "4,8", "--deep-channels", "8,8"]
        train_hand.main(["--stage", "locator", "--out", os.path.join(runs, "loc")] + small + common)
        locator = os.path.join(runs, "loc", "best.pt")
        train_hand.main(["--stage", "classifier", "--out", os.path.join(runs, "cls"), "--locator", locator,
                         "--hand-size", "16", "--hand-channels", "4,4,8,8", "--hidden", "8", "--fusion", "sum",
                         "--aux-weight", "1.0", "--feature-drop", "0", "--true-centre-fraction", "0",
                         "--hand-side", "0.45", "--centre-jitter", "0.06", "--no-hand-flip", "--centre-window", "2"]
                        + common)
        state = torch.load(os.path.join(runs, "cls", "best.pt"), map_location="cpu")
        self.assertEqual(state["config"]["fusion"], "sum")
        self.assertEqual(state["hand_crop"]["side_over_box_height"], 0.45)
        self.assertEqual(window_radius_of(state["hand_crop"]), 2)
        self.assertIs(state["hand_crop"]["locator_mirror_average"], False)
        # --mirror-average: trained and validated at the mirror read's centres and features, and the
        # checkpoint says so, so evaluate.py (and the runtime) read the locator that way: its val
        # accuracy is the run's own.
        train_hand.main(["--stage", "classifier", "--out", os.path.join(runs, "cls_mirror"), "--locator", locator,
                         "--hand-size", "16", "--hand-channels", "4,4,8,8", "--hidden", "8", "--fusion", "late",
                         "--aux-weight", "1.0", "--hand-side", "0.45", "--centre-window", "2", "--mirror-average"]
                        + common)
        mirrored = torch.load(os.path.join(runs, "cls_mirror", "best.pt"), map_location="cpu")
        self.assertIs(mirrored["hand_crop"]["locator_mirror_average"], True)
        from training import evaluate
        report = os.path.join(folder, "eval_mirror.json")
        evaluate.main(["--data", data, "--split", "val", "--cache", os.path.join(folder, "cache"), "--workers", "0",
                       "--hand-locator", locator, "--hand-classifier", os.path.join(runs, "cls_mirror", "best.pt"),
                       "--out-json", report])
        with open(report) as f:
            classification = json.load(f)["classification"]
        self.assertIs(classification["locator_mirror_average"], True)
        self.assertAlmostEqual(classification["accuracy"], mirrored["val"]["metric"], places=6)
        train_hand.main(["--stage", "locator", "--out", os.path.join(runs, "loc2"), "--init-from", locator]
                        + small + common)
        self.assertTrue(os.path.isfile(os.path.join(runs, "loc2", "best.pt")))
        self._fine_tune_of_an_export_starts_where_the_export_is(
            folder, "hand_locator", locator, ["--stage", "locator"] + small + common,
            (torch.rand(4, 3, 32, 32) * 2 - 1,))
        self._fine_tune_of_an_export_starts_where_the_export_is(
            folder, "hand_classifier", os.path.join(runs, "cls", "best.pt"),
            ["--stage", "classifier", "--locator", locator, "--hand-size", "16", "--hand-channels", "4,4,8,8",
             "--hidden", "8", "--fusion", "sum", "--hand-side", "0.45", "--centre-window", "2"] + common,
            (torch.rand(4, 3, 16, 16) * 2 - 1, torch.rand(4, 8)))
        # Classifier warm starts at lr 0 (the weights stay as initialised): on the same locator the
        # person head is the checkpoint's; on another locator it starts again as that locator's guess.
        classifier = ["--hand-size", "16", "--hand-channels", "4,4,8,8", "--hidden", "8", "--fusion", "sum",
                      "--hand-side", "0.45", "--init-from", os.path.join(runs, "cls", "best.pt"), "--lr", "0"]
        for name, loc in (("same", locator), ("other", os.path.join(runs, "loc2", "best.pt"))):
            train_hand.main(["--stage", "classifier", "--out", os.path.join(runs, name), "--locator", loc]
                            + classifier + common)
        head = lambda run, key: torch.load(os.path.join(runs, run, "best.pt"), map_location="cpu")["model"][key]
        for key, locator_key in (("person_head.weight", "cls.weight"), ("person_head.bias", "cls.bias")):
            torch.testing.assert_close(head("same", key), head("cls", key))
            torch.testing.assert_close(head("other", key), head("loc2", locator_key))
            self.assertFalse(torch.equal(head("loc2", locator_key), head("cls", key)))

    def test_the_paper_gvit_trains_as_the_locator_and_as_the_classifier_trunk(self):
        from training import train_hand
        folder, data, runs, cache = tiny_hand_set(self, "urgr_train_hand_gvit_", seed=8)
        common = ["--data", data, "--cache", cache, "--max-steps", "2", "--batch-size", "4", "--no-progress",
                  "--threads", "1", "--warmup-steps", "1"]
        gvit = ["--gvit-dim", "16", "--gvit-depth", "1", "--gvit-gcn-channels", "4,8"]
        train_hand.main(["--stage", "locator", "--out", os.path.join(runs, "loc"), "--locator-size", "32",
                         "--locator-arch", "gvit", "--gvit-readout", "heat"] + gvit + common)
        locator, state = load_hand_checkpoint(os.path.join(runs, "loc", "best.pt"), "hand_locator")
        self.assertEqual(state["config"]["arch"], "gvit")
        self.assertEqual(state["config"]["gvit"]["readout"], "heat")
        self.assertEqual((locator.grid, locator.feature_size), (8, 32))
        train_hand.main(["--stage", "classifier", "--out", os.path.join(runs, "cls"), "--locator",
                         os.path.join(runs, "loc", "best.pt"), "--hand-size", "16", "--hand-trunk", "gvit",
                         "--gvit-patch", "4", "--fusion", "late", "--hand-side", "0.45"] + gvit + common)
        classifier, state = load_hand_checkpoint(os.path.join(runs, "cls", "best.pt"), "hand_classifier")
        self.assertEqual(state["config"]["trunk"], "gvit")
        self.assertEqual(classifier.trunk.vit.n_patches, 16)
        logits = classifier(torch.rand(3, 3, 16, 16) * 2 - 1, torch.rand(3, 32))
        self.assertEqual(tuple(logits.shape), (3, 6))

    def _fine_tune_of_an_export_starts_where_the_export_is(self, folder, task, checkpoint, stage_args, inputs):
        """--init-from an exported .onnx (BatchNorms folded): at lr 0, the run's net still computes the
        export's function, because the imported BatchNorms took the training crops' statistics
        before the training-mode steps moved them (without that, those steps renormalise each layer)."""
        from training import export_onnx
        from training import train_hand
        out, runs = os.path.join(folder, "models"), os.path.join(folder, "runs")
        export_onnx.main(["--checkpoint", checkpoint, "--out-dir", out, "--fixture-dir", ""])
        onnx_path = os.path.join(out, f"{task}.onnx")
        exported, _ = load_hand_checkpoint(onnx_path, task)

        def outputs(net):
            with torch.no_grad():
                out = net(*inputs)
            return out if isinstance(out, tuple) else (out,)

        def drift(run):
            tuned, _ = load_hand_checkpoint(os.path.join(runs, run, "best.pt"), task)
            return max(float((a - b).abs().max()) for a, b in zip(outputs(tuned), outputs(exported)))
        args = stage_args + ["--init-from", onnx_path, "--lr", "0", "--weight-decay", "0"]
        train_hand.main(args + ["--out", os.path.join(runs, f"{task}_from_onnx")])
        with unittest.mock.patch.object(train_hand, "calibrate_batchnorm", lambda *a, **k: 0):
            train_hand.main(args + ["--out", os.path.join(runs, f"{task}_uncalibrated")])
        calibrated, uncalibrated = drift(f"{task}_from_onnx"), drift(f"{task}_uncalibrated")
        print(f"{task} drift from the export at lr 0: calibrated {calibrated:.4g}, uncalibrated {uncalibrated:.4g}")
        self.assertLess(calibrated, 0.25 * uncalibrated)

def tiny_hand_set(test, prefix, seed):
    """(folder, data, runs, cache): a fresh tiny dataset with hand boxes in a folder removed after `test`."""
    folder = tempfile.mkdtemp(prefix=prefix)
    test.addCleanup(shutil.rmtree, folder, ignore_errors=True)
    data, runs, cache = (os.path.join(folder, name) for name in ("data", "runs", "cache"))
    generate(data, per_class=4, seed=seed)
    add_hand_boxes(data)
    return folder, data, runs, cache


class FuseHandCommandTest(unittest.TestCase):
    """fuse_hand.py: a hand-only net + a locator -> one late-fusion classifier whose logits are the
    locator's guess + w x the hand-only head, w the best of --weights on val; exportable."""

    def test_the_fused_net_is_the_weighted_sum_and_exports(self):
        from training import export_onnx
        from training import fuse_hand
        from training import train_hand
        from training.urgr_train.engine import validation_loader
        from training.urgr_train.hand_stage import classifier_dataset, load_hand_checkpoint
        folder, data, runs, cache = tiny_hand_set(self, "urgr_fuse_hand_", 9)
        common = ["--data", data, "--cache", cache, "--max-steps", "3", "--batch-size", "4", "--no-progress",
                  "--threads", "1", "--warmup-steps", "1"]
        train_hand.main(["--stage", "locator", "--out", os.path.join(runs, "loc"), "--locator-size", "32",
                         "--stem-channels", "4,8", "--deep-channels", "8,8"] + common)
        locator_path = os.path.join(runs, "loc", "best.pt")
        hand_args = ["--stage", "classifier", "--locator", locator_path, "--hand-size", "16", "--hand-channels",
                     "4,4,8,8", "--hidden", "8", "--hand-side", "0.45", "--centre-window", "1"]
        train_hand.main(hand_args + ["--out", os.path.join(runs, "hand"), "--fusion", "concat", "--aux-weight", "1",
                                     "--feature-drop", "1"] + common)
        fuse_hand.main(["--hand", os.path.join(runs, "hand", "best.pt"), "--locator", locator_path, "--data", data,
                        "--cache", cache, "--weights", "0.5,3", "--out", os.path.join(runs, "fused")])
        fused, state = load_hand_checkpoint(os.path.join(runs, "fused", "best.pt"), "hand_classifier")
        hand_net, _ = load_hand_checkpoint(os.path.join(runs, "hand", "best.pt"), "hand_classifier")
        locator, _ = load_hand_checkpoint(locator_path, "hand_locator")
        self.assertEqual(state["config"]["fusion"], "late")
        self.assertEqual(state["hand_crop"]["window_radius"], 1, "the hand net's centre rule")
        w = state["late_fusion"]["weight"]
        by_weight = {float(k): v for k, v in state["late_fusion"]["val_accuracy_by_weight"].items()}
        self.assertEqual(set(by_weight), {0.5, 3.0})
        self.assertGreater(w, 0, "so that the hand term below counts")
        self.assertEqual(by_weight[w], max(by_weight.values()))
        self.assertAlmostEqual(state["val"]["metric"], by_weight[w], places=6)
        val_set, _ = classifier_dataset(data, "val", locator, 16, 0.45, 6.5, cache, window_radius=1)
        batch = next(iter(validation_loader(val_set, 8, 0)))
        with torch.no_grad():
            expected = locator.cls(batch["features"]) + w * hand_net(batch["hand"], batch["features"], True)[1]
            torch.testing.assert_close(fused(batch["hand"], batch["features"]), expected)
        out = os.path.join(folder, "models")
        export_onnx.main(["--checkpoint", os.path.join(runs, "fused", "best.pt"), "--out-dir", out, "--fixture-dir", ""])
        with open(os.path.join(out, "hand_classifier.json")) as f:
            sidecar = json.load(f)
        self.assertEqual(sidecar["training"]["late_fusion"]["weight"], w)
        self.assertEqual(sidecar["hand_crop"]["centre"], "hand_locator_window_mean")
        self.assertIs(sidecar["hand_crop"]["locator_mirror_average"], False)
        # --mirror-average: w is chosen on val with the locator read on the crop and its mirror, and
        # the choice travels to the sidecar, so the runtime reads the locator the same way.
        fuse_hand.main(["--hand", os.path.join(runs, "hand", "best.pt"), "--locator", locator_path, "--data", data,
                        "--cache", cache, "--weights", "0.5,3", "--mirror-average",
                        "--out", os.path.join(runs, "mirror")])
        mirrored, state = load_hand_checkpoint(os.path.join(runs, "mirror", "best.pt"), "hand_classifier")
        self.assertIs(state["hand_crop"]["locator_mirror_average"], True)
        val_set, _ = classifier_dataset(data, "val", locator, 16, 0.45, 6.5, cache, window_radius=1,
                                        mirror_average=True)
        with torch.no_grad():
            correct = [int(mirrored(b["hand"], b["features"]).argmax(1).eq(b["label"]).sum())
                       for b in validation_loader(val_set, 8, 0)]
        self.assertAlmostEqual(state["val"]["metric"], sum(correct) / len(val_set), places=6)
        # evaluate.py reads the reading from the checkpoint: on val it gives what the fusion scored.
        from training import evaluate
        report = os.path.join(folder, "eval.json")
        evaluate.main(["--data", data, "--split", "val", "--cache", cache, "--hand-locator", locator_path,
                       "--hand-classifier", os.path.join(runs, "mirror", "best.pt"), "--workers", "0",
                       "--out-json", report, "--out-records", os.path.join(folder, "records.csv")])
        with open(report) as f:
            classification = json.load(f)["classification"]
        self.assertIs(classification["locator_mirror_average"], True)
        self.assertAlmostEqual(classification["accuracy"], state["val"]["metric"], places=6)
        # --out-records: one row per val sample, whose truth / prediction pairs make the confusion matrix.
        import csv
        with open(os.path.join(folder, "records.csv"), newline="") as f:
            rows = list(csv.DictReader(f))
        self.assertEqual(len(rows), classification["count"])
        self.assertEqual({r["image"] for r in rows}, {r["image"] for r in val_set.records})
        matrix = [[0] * len(GESTURES) for _ in GESTURES]
        for r in rows:
            matrix[GESTURES.index(r["gesture"])][GESTURES.index(r["predicted"])] += 1
            self.assertEqual(int(r["correct"]), int(r["gesture"] == r["predicted"]))
        self.assertEqual(matrix, classification["confusion"])
        export_onnx.main(["--checkpoint", os.path.join(runs, "mirror", "best.pt"), "--out-dir", out,
                          "--fixture-dir", ""])
        with open(os.path.join(out, "hand_classifier.json")) as f:
            self.assertIs(json.load(f)["hand_crop"]["locator_mirror_average"], True)
        # The exported pair, read back by evaluate.py (onnx_import), scores what the checkpoints scored.
        export_onnx.main(["--checkpoint", locator_path, "--out-dir", out, "--fixture-dir", ""])
        onnx_report = os.path.join(folder, "eval_onnx.json")
        evaluate.main(["--data", data, "--split", "val", "--cache", cache, "--workers", "0",
                       "--hand-locator", os.path.join(out, "hand_locator.onnx"),
                       "--hand-classifier", os.path.join(out, "hand_classifier.onnx"), "--out-json", onnx_report])
        with open(onnx_report) as f:
            from_onnx = json.load(f)["classification"]
        self.assertEqual(from_onnx["accuracy"], classification["accuracy"])
        self.assertEqual(from_onnx["confusion"], classification["confusion"])
        self.assertIs(from_onnx["locator_mirror_average"], True)
        # --mirror-read off reads the locator on the crop alone (urgr_node's ~hand_mirror_read off), as
        # the classifier's dataset does without the mirror average.
        plain_report = os.path.join(folder, "eval_plain.json")
        evaluate.main(["--data", data, "--split", "val", "--cache", cache, "--workers", "0", "--mirror-read", "off",
                       "--hand-locator", locator_path, "--hand-classifier", os.path.join(runs, "mirror", "best.pt"),
                       "--out-json", plain_report])
        with open(plain_report) as f:
            plain = json.load(f)["classification"]
        self.assertIs(plain["locator_mirror_average"], False)
        plain_set, _ = classifier_dataset(data, "val", locator, 16, 0.45, 6.5, cache, window_radius=1,
                                          mirror_average=False)
        with torch.no_grad():
            correct = [int(mirrored(b["hand"], b["features"]).argmax(1).eq(b["label"]).sum())
                       for b in validation_loader(plain_set, 8, 0)]
        self.assertAlmostEqual(plain["accuracy"], sum(correct) / len(plain_set), places=6)
        self.check_the_pair_is_recorded(folder, data, cache, out, locator_path, os.path.join(runs, "mirror", "best.pt"))
        # A net whose hand head is not one linear layer (sum fusion) cannot be fused.
        train_hand.main(hand_args + ["--out", os.path.join(runs, "sum"), "--fusion", "sum"] + common)
        with self.assertRaises(SystemExit) as refused:
            fuse_hand.main(["--hand", os.path.join(runs, "sum", "best.pt"), "--locator", locator_path, "--data", data,
                            "--cache", cache, "--out", os.path.join(runs, "bad")])
        self.assertIn("single linear hand-only head", str(refused.exception))


    def check_the_pair_is_recorded(self, folder, data, cache, out, locator_path, fused_path):
        """The classifier records the locator it was fused for (hand_stage.locator_probe), the export
        puts it where urgr::HandStage checks it, and evaluate.py / pair_hand_models.py refuse another
        locator with the same feature count."""
        from training import evaluate
        from training import pair_hand_models
        from training.urgr_train.hand_stage import check_locator_pair, load_hand_checkpoint, locator_probe
        locator, _ = load_hand_checkpoint(locator_path, "hand_locator")
        _, fused_state = load_hand_checkpoint(fused_path, "hand_classifier")
        self.assertEqual(fused_state["locator"]["probe"], locator_probe(locator))
        with open(os.path.join(out, "hand_classifier.json")) as f:
            sidecar = json.load(f)
        self.assertEqual(sidecar["inputs"]["person_features"]["locator_probe"], locator_probe(locator))
        self.assertNotIn("probe", sidecar["training"]["locator"], "written once, where the runtime reads it")
        # The exported locator (OpenCV-checked, read back through onnx_import) passes its own probe.
        exported, _ = load_hand_checkpoint(os.path.join(out, "hand_locator.onnx"), "hand_locator")
        _, imported_state = load_hand_checkpoint(os.path.join(out, "hand_classifier.onnx"), "hand_classifier")
        self.assertTrue(check_locator_pair(exported, imported_state, "exported", "classifier"))
        # Another locator of the same architecture and feature count is refused, here and by evaluate.py.
        torch.manual_seed(123)
        config = {"image_size": 32, "stem_channels": [4, 8], "deep_channels": [8, 8]}  # the locator's, above
        other_path = os.path.join(folder, "other_locator.pt")
        torch.save({"task": "hand_locator", "config": config, "model": build_hand_locator(**config).state_dict()},
                   other_path)
        with self.assertRaises(SystemExit) as refused:
            evaluate.main(["--data", data, "--split", "val", "--cache", cache, "--workers", "0",
                           "--hand-locator", other_path, "--hand-classifier", fused_path])
        self.assertIn("fused for another hand locator", str(refused.exception))
        # pair_hand_models.py: adds the probe to a sidecar that lacks it, then leaves it alone; refuses
        # a sidecar that records another locator.
        del sidecar["inputs"]["person_features"]["locator_probe"]
        with open(os.path.join(out, "hand_classifier.json"), "w") as f:
            json.dump(sidecar, f)
        pair = ["--locator", os.path.join(out, "hand_locator.onnx"), "--classifier", os.path.join(out, "hand_classifier.onnx")]
        pair_hand_models.main(pair)
        with open(os.path.join(out, "hand_classifier.json")) as f:
            restamped = json.load(f)["inputs"]["person_features"]["locator_probe"]
        self.assertLessEqual(max(abs(a - b) for a, b in zip(restamped["features"], locator_probe(locator)["features"])), 1e-4)
        def sidecar_text():
            with open(os.path.join(out, "hand_classifier.json")) as f:
                return f.read()
        before = sidecar_text()
        pair_hand_models.main(pair)
        self.assertEqual(sidecar_text(), before, "a fitting probe is kept")
        restamped["features"] = [v + 1.0 for v in restamped["features"]]
        sidecar["inputs"]["person_features"]["locator_probe"] = restamped
        with open(os.path.join(out, "hand_classifier.json"), "w") as f:
            json.dump(sidecar, f)
        with self.assertRaises(SystemExit) as refused:
            pair_hand_models.main(pair)
        self.assertIn("already records another locator", str(refused.exception))


class SrFrontTrainingTest(unittest.TestCase):
    """train_hand.py --sr-model hqnet: the locator trains and validates behind HQ-Net (the fair SR
    row), the checkpoint says so, and fuse_hand.py and evaluate.py put the same front before it."""

    def test_a_locator_trained_behind_hqnet_is_read_behind_it(self):
        from training import evaluate
        from training import fuse_hand
        from training import train_hand
        from training.urgr_train.engine import save_checkpoint
        from training.urgr_train.models import build_hqnet
        folder, data, runs, cache = tiny_hand_set(self, "urgr_sr_locator_", 11)
        torch.manual_seed(3)
        hq_config = dict(image_size=32, width=4, edge_width=4, latent=[8, 8, 16])
        hqnet = build_hqnet(**hq_config)
        torch.nn.init.normal_(hqnet.out.weight, std=0.5)  # an untrained HQ-Net is the identity
        hq_path = os.path.join(folder, "hqnet.pt")
        save_checkpoint(hq_path, model=hqnet.state_dict(), task="hqnet", config=hq_config)
        # A high rate, so that the tiny locator's outputs depend on its input after 4 steps.
        common = ["--data", data, "--cache", cache, "--max-steps", "4", "--batch-size", "4", "--no-progress",
                  "--threads", "1", "--warmup-steps", "1", "--lr", "0.05", "--locator-size", "32",
                  "--stem-channels", "4,8", "--deep-channels", "8,8"]
        front = ["--sr-model", "hqnet", "--hqnet-checkpoint", hq_path, "--sr-max-diag", "1e9"]  # every crop
        train_hand.main(["--stage", "locator", "--out", os.path.join(runs, "plain")] + common)
        train_hand.main(["--stage", "locator", "--out", os.path.join(runs, "sr")] + common + front)
        plain_path, sr_path = (os.path.join(runs, name, "best.pt") for name in ("plain", "sr"))
        plain, plain_state = load_hand_checkpoint(plain_path, "hand_locator")
        located, state = load_hand_checkpoint(sr_path, "hand_locator")
        self.assertEqual(plain_state["sr_front"], {"model": "none"})
        self.assertEqual(state["sr_front"], {"model": "hqnet", "hqnet_checkpoint": hq_path, "max_diag": 1e9})
        # Same seed, same draws: only the front differs, so the steps must have seen it.
        self.assertFalse(all(torch.equal(a, b) for a, b in zip(plain.state_dict().values(),
                                                                 located.state_dict().values())))
        # Validation ran behind the front: its loss is the one of the restored val crops.
        val_set = HandLocatorDataset(data, "val", 32, located.grid, cache_dir=cache)
        labels = torch.tensor([GESTURES.index(r["gesture"]) for r in val_set.records])
        behind = hqnet_front(hqnet.eval(), val_set.records, 1e9)
        losses = [F.cross_entropy(locate(located, val_set, enhance=e)[3], labels).item() for e in (behind, None)]
        self.assertAlmostEqual(losses[0], state["val"]["loss"], places=5)
        self.assertNotAlmostEqual(losses[1], state["val"]["loss"], places=3)
        # The hand-only net, the fusion and evaluate.py read the locator behind the same front.
        train_hand.main(["--stage", "classifier", "--locator", sr_path, "--hand-size", "16", "--hand-channels",
                         "4,4,8,8", "--hidden", "8", "--fusion", "concat", "--aux-weight", "1", "--feature-drop", "1",
                         "--out", os.path.join(runs, "hand")] + common[:-6])  # without the locator's sizes
        # w = 0: the fused net is the locator's guess, so its val loss is the guess's behind the front.
        fuse_hand.main(["--hand", os.path.join(runs, "hand", "best.pt"), "--locator", sr_path, "--data", data,
                        "--cache", cache, "--weights", "0", "--out", os.path.join(runs, "fused")])
        _, fused = load_hand_checkpoint(os.path.join(runs, "fused", "best.pt"), "hand_classifier")
        self.assertEqual(fused["locator"]["sr_front"]["model"], "hqnet")
        self.assertAlmostEqual(fused["val"]["loss"], losses[0], places=5)
        self.assertGreater(abs(losses[0] - losses[1]), 1e-3, "the front must matter for the checks to mean anything")
        reports = {}
        for name, extra in (("trained", []), ("none", ["--sr-model", "none"])):
            report = os.path.join(folder, f"eval_{name}.json")
            evaluate.main(["--data", data, "--split", "val", "--cache", cache, "--hand-locator", sr_path,
                           "--hand-classifier", os.path.join(runs, "fused", "best.pt"), "--workers", "0",
                           "--out-json", report] + extra)
            with open(report) as f:
                reports[name] = json.load(f)["classification"]
        self.assertEqual(reports["trained"]["sr_model"], "hqnet")
        self.assertEqual(reports["none"]["sr_model"], "none")
        self.assertEqual(reports["none"]["locator_sr_front"]["model"], "hqnet")
        self.assertAlmostEqual(reports["trained"]["accuracy"], fused["val"]["metric"], places=6)
        self.assertEqual(reports["trained"]["enhanced_fraction"], 1.0)

    def test_an_hqnet_front_that_is_missing_or_of_another_size_is_refused(self):
        from training.urgr_train.engine import save_checkpoint
        from training.urgr_train.models import build_hqnet
        from training.urgr_train.sr import build_front
        folder = tempfile.mkdtemp(prefix="urgr_sr_front_")
        self.addCleanup(shutil.rmtree, folder, ignore_errors=True)
        config = dict(image_size=32, width=4, edge_width=4, latent=[8, 8, 16])
        path = os.path.join(folder, "hqnet.pt")
        save_checkpoint(path, model=build_hqnet(**config).state_dict(), task="hqnet", config=config)
        records = [{"person_box": [0, 0, 10, 30]}]
        self.assertIsNotNone(build_front({"model": "hqnet", "hqnet_checkpoint": path}, 32)[0](records))
        for front, size, message in (({"model": "hqnet", "hqnet_checkpoint": path + ".gone"}, 32, "missing"),
                                     ({"model": "hqnet", "hqnet_checkpoint": path}, 96, "32-px"),
                                     ({"model": "esrgan"}, 32, "unknown SR front")):
            with self.assertRaises(SystemExit) as refused:
                build_front(front, size)
            self.assertIn(message, str(refused.exception))
        for_records, interpolation = build_front({"model": "bicubic"}, 32)
        self.assertEqual((for_records(records), interpolation), (None, "cubic"))

    def test_the_front_options_are_refused_where_they_do_not_apply(self):
        from training import train_hand
        for argv, message in ((["--stage", "locator", "--sr-model", "hqnet"], "go together"),
                              (["--stage", "locator", "--hqnet-checkpoint", "x.pt"], "go together"),
                              (["--stage", "classifier", "--locator", "l.pt", "--sr-model", "bicubic"],
                               "locator option"),
                              (["--stage", "locator", "--mirror-average"], "classifier option")):
            with self.assertRaises(SystemExit), unittest.mock.patch("sys.stderr") as stderr:
                train_hand.parse_args(argv + ["--data", "d", "--out", "o"])
            self.assertIn(message, "".join(str(c.args[0]) for c in stderr.write.call_args_list))


class SumFusionTest(unittest.TestCase):
    def setUp(self):
        torch.manual_seed(0)
        self.locator = build_hand_locator(image_size=32, stem_channels=[4, 8], deep_channels=[8, 12]).eval()
        self.config = dict(image_size=16, channels=[4, 4, 8, 8], features=12, hidden=8, fusion="sum")

    def test_the_logits_are_the_hand_head_plus_the_locator_guess_after_init(self):
        classifier = build_hand_classifier(**self.config).eval()
        classifier.init_person_head(self.locator)
        with torch.no_grad():  # a random tiny trunk varies little with its input: make the hand term visible
            classifier.hand_head[-1].weight.mul_(100)
        crop = torch.rand(2, 3, 32, 32)
        _, guess, features = self.locator(crop)
        hand = torch.rand(2, 3, 16, 16)
        logits, hand_logits = classifier(hand, features, with_aux=True)
        torch.testing.assert_close(logits - hand_logits, guess)
        # The hand branch is a separate term: changing the hand crop changes only hand_logits' share.
        logits2, hand_logits2 = classifier(torch.rand(2, 3, 16, 16), features, with_aux=True)
        torch.testing.assert_close(logits2 - hand_logits2, guess)
        self.assertGreater(float((hand_logits2 - hand_logits).abs().max()), 1e-4)

    def test_an_unknown_fusion_is_refused(self):
        with self.assertRaises(ValueError):
            build_hand_classifier(**dict(self.config, fusion="product"))

    def test_warm_start_loads_weights_and_refuses_another_architecture(self):
        from training import train_hand
        folder = tempfile.mkdtemp(prefix="urgr_warm_start_test_")
        self.addCleanup(shutil.rmtree, folder, ignore_errors=True)
        cfg = {"image_size": 32, "stem_channels": [4, 8], "deep_channels": [8, 12]}
        path = os.path.join(folder, "best.pt")
        torch.save({"task": "hand_locator", "config": cfg, "model": self.locator.state_dict(), "epoch": 3}, path)
        fresh = build_hand_locator(**cfg)
        train_hand.warm_start(fresh, path, "hand_locator", cfg)
        for name, value in self.locator.state_dict().items():
            torch.testing.assert_close(fresh.state_dict()[name], value)
        with self.assertRaises(SystemExit):
            train_hand.warm_start(build_hand_locator(**dict(cfg, deep_channels=[8, 16])), path, "hand_locator",
                                  dict(cfg, deep_channels=[8, 16]))
        with self.assertRaises(SystemExit):
            train_hand.warm_start(fresh, path, "hand_classifier", cfg)


if __name__ == "__main__":
    unittest.main()
