"""Crop cache and SR memo: cached crops are the runtime crops byte for byte (augmentation, frame
borders, HQ-Net pairs included), a change of labels or images selects a fresh cache, and the SR memo
holds what the SR front computes online."""
import json
import os
import shutil
import tempfile
import unittest

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
from tiny_dataset import FRAME_H, FRAME_W, generate
from training.urgr_train.crop import crop_person
from training.urgr_train.crop_cache import CropCache, envelope
from training.urgr_train.dataset import Augmenter, GestureDataset, HQPairDataset, read_labels, select_split
from training.urgr_train.models import build_hqnet
from training.urgr_train.sr import SrMemo

SIZE = 32


def add_border_records(folder):
    """Boxes that touch or cross the frame edges, so the clamping of the crop rule is exercised."""
    with open(os.path.join(folder, "labels.jsonl"), encoding="utf-8") as f:
        first = json.loads(f.readline())
    boxes = [[0, 0, 20, 30], [FRAME_W - 12, FRAME_H - 25, 12, 25], [-3.5, 40.25, 18.5, 33.75],
             [FRAME_W - 30.7, -2.2, 31.0, 50.9]]
    with open(os.path.join(folder, "labels.jsonl"), "a", encoding="utf-8") as f:
        for box in boxes:
            f.write(json.dumps({**first, "person_box": box, "split": "train"}) + "\n")


class CropCacheTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.folder = tempfile.mkdtemp(prefix="urgr_cache_data_")
        generate(cls.folder, per_class=4, seed=11)
        add_border_records(cls.folder)
        cls.cache_dir = tempfile.mkdtemp(prefix="urgr_cache_")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.folder, ignore_errors=True)
        shutil.rmtree(cls.cache_dir, ignore_errors=True)

    def test_cached_gesture_crops_equal_runtime_crops(self):
        for augment in (False, True):
            for interpolation in ("runtime", "cubic"):
                plain = GestureDataset(self.folder, "train", SIZE, augment=augment, seed=4,
                                       interpolation=interpolation, with_edges=True)
                cached = GestureDataset(self.folder, "train", SIZE, augment=augment, seed=4,
                                        interpolation=interpolation, with_edges=True, cache_dir=self.cache_dir,
                                        cache_workers=1)
                self.assertIsNotNone(cached.cache)
                for epoch in (0, 3):
                    plain.set_epoch(epoch)
                    cached.set_epoch(epoch)
                    for i in range(len(plain)):
                        a, b = plain[i], cached[i]
                        self.assertTrue(torch.equal(a["image"], b["image"]), f"record {i} epoch {epoch}")
                        self.assertTrue(torch.equal(a["edges"], b["edges"]))
                        self.assertEqual((a["label"], a["distance"], a["diag"]), (b["label"], b["distance"], b["diag"]))

    def test_cached_hq_pairs_equal_runtime_pairs(self):
        for interpolation in ("runtime", "cubic"):
            plain = HQPairDataset(self.folder, "all", SIZE, augment=True, seed=2, input_interpolation=interpolation)
            cached = HQPairDataset(self.folder, "all", SIZE, augment=True, seed=2, input_interpolation=interpolation,
                                   cache_dir=self.cache_dir, cache_workers=1)
            self.assertEqual({plain[i]["kind"] for i in range(len(plain))}, {"hr", "degraded"})
            for i in range(len(plain)):
                a, b = plain[i], cached[i]
                for key in ("input", "edges", "target"):
                    self.assertTrue(torch.equal(a[key], b[key]), f"{key} of pair {i}")

    def test_jitter_stays_inside_the_envelope(self):
        rng = np.random.default_rng(0)
        augmenter = Augmenter(True)
        for _ in range(300):
            w, h = rng.uniform(3, 200, 2)
            box = [rng.uniform(-20, 620), rng.uniform(-20, 460), w, h]
            try:
                x0, y0, x1, y1 = envelope(box, 640, 480, 6.5, Augmenter.BOX_JITTER)
            except ValueError:
                continue  # the box is outside the frame: the crop rule refuses it too
            frame = rng.integers(0, 255, (480, 640, 3), dtype=np.uint8)
            for _ in range(5):
                jittered = augmenter.jitter_box(box, rng)
                try:
                    expected = crop_person(frame, jittered, SIZE, SIZE)
                except ValueError:
                    continue
                got = crop_person(frame[y0:y1, x0:x1], jittered, SIZE, SIZE, origin=(x0, y0), frame_size=(640, 480))
                self.assertTrue(np.array_equal(expected, got), f"box {box} jittered to {jittered}")

    def test_crop_outside_region_is_refused(self):
        frame = np.zeros((480, 640, 3), np.uint8)
        with self.assertRaises(ValueError) as ctx:
            crop_person(frame[100:200, 100:200], [50, 50, 40, 80], SIZE, SIZE, origin=(100, 100), frame_size=(640, 480))
        self.assertIn("region", str(ctx.exception))

    def labels_copy(self):
        folder = tempfile.mkdtemp(prefix="urgr_cache_labels_")
        self.addCleanup(shutil.rmtree, folder, ignore_errors=True)
        for name in os.listdir(self.folder):
            shutil.copy2(os.path.join(self.folder, name), folder)
        return folder

    def test_changed_labels_or_images_select_a_fresh_cache(self):
        folder = self.labels_copy()
        cache_dir = tempfile.mkdtemp(prefix="urgr_cache_inval_")
        self.addCleanup(shutil.rmtree, cache_dir, ignore_errors=True)
        first = GestureDataset(folder, "val", SIZE, cache_dir=cache_dir, cache_workers=1)
        again = GestureDataset(folder, "val", SIZE, cache_dir=cache_dir, cache_workers=1)
        self.assertEqual(first.cache.path, again.cache.path)  # unchanged: reused
        # Move one box: the labels hash changes, a new cache is built, the stale one removed.
        path = os.path.join(folder, "labels.jsonl")
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
        row = next(i for i, line in enumerate(lines) if json.loads(line)["split"] == "val")
        record = json.loads(lines[row])
        record["person_box"] = [record["person_box"][0] + 5, *record["person_box"][1:]]
        lines[row] = json.dumps(record)
        with open(path, "w", encoding="utf-8") as f:
            f.write("\n".join(lines) + "\n")
        moved = GestureDataset(folder, "val", SIZE, cache_dir=cache_dir, cache_workers=1)
        self.assertNotEqual(moved.cache.path, first.cache.path)
        self.assertFalse(os.path.exists(first.cache.path))
        plain = GestureDataset(folder, "val", SIZE)
        for i in range(len(plain)):
            self.assertTrue(torch.equal(plain[i]["image"], moved[i]["image"]))
        # A subset of the split gets its own cache and leaves the full one alone (a run may have it open).
        subset = GestureDataset(folder, "val", SIZE, records=moved.records[:2], cache_dir=cache_dir, cache_workers=1)
        self.assertNotEqual(subset.cache.path, moved.cache.path)
        self.assertTrue(os.path.exists(moved.cache.path))
        # Another split's cache is left alone; a rewritten image file changes the key as well.
        train = GestureDataset(folder, "train", SIZE, cache_dir=cache_dir, cache_workers=1)
        image = os.path.join(folder, record["image"])
        stamp = os.stat(image).st_mtime_ns + 10 ** 9
        os.utime(image, ns=(stamp, stamp))
        touched = GestureDataset(folder, "val", SIZE, cache_dir=cache_dir, cache_workers=1)
        self.assertNotEqual(touched.cache.path, moved.cache.path)
        self.assertTrue(os.path.exists(train.cache.path))

    def test_cache_refuses_other_parameters(self):
        records = select_split(read_labels(self.folder), "val")
        cache = CropCache.open(self.cache_dir, self.folder, records, "val", 6.5, 0.05, SIZE, workers=1, log=None)
        with self.assertRaises(ValueError):
            cache.check(7.0, 0.05)
        with self.assertRaises(ValueError):
            cache.check(6.5, 0.1)
        with self.assertRaises(ValueError):
            cache.check(6.5, 0.05, SIZE * 2)
        with self.assertRaises(KeyError):
            cache.frame({"_line": 10 ** 6})


class SrMemoTest(unittest.TestCase):
    def setUp(self):
        self.folder = tempfile.mkdtemp(prefix="urgr_memo_data_")
        self.addCleanup(shutil.rmtree, self.folder, ignore_errors=True)
        generate(self.folder, per_class=3, seed=5)
        self.cache_dir = os.path.join(self.folder, "cache")
        torch.manual_seed(0)
        hqnet = build_hqnet(image_size=SIZE, width=4, edge_width=4, latent=[8, 8, 16])
        torch.nn.init.normal_(hqnet.out.weight, std=0.3)  # the zero-initialised residual would be the identity
        self.checkpoint = os.path.join(self.folder, "hqnet.pt")
        torch.save({"task": "hqnet", "model": hqnet.state_dict(),
                    "config": {"image_size": SIZE, "width": 4, "edge_width": 4, "latent": [8, 8, 16]}}, self.checkpoint)
        from training import train_gvit
        self.front = train_gvit.SrFront("hqnet", self.checkpoint, 60.0, SIZE, torch.device("cpu"))

    def test_memo_holds_the_online_sr_inputs(self):
        dataset = GestureDataset(self.folder, "train", SIZE, augment=True, seed=1, with_edges=True,
                                 cache_dir=self.cache_dir, cache_workers=1)
        memo = SrMemo(dataset, self.front, self.checkpoint, 2, batch_size=5, log=None)
        enhanced = 0
        for epoch in (0, 1, 2):
            memo.set_epoch(epoch)
            dataset.set_epoch(epoch % 2)
            for i in range(len(dataset)):
                item = dataset[i]
                batch = {k: (v[None] if torch.is_tensor(v) else torch.tensor([v])) for k, v in item.items()}
                online = self.front(batch, torch.device("cpu"))[0]
                got = memo[i]
                # The same pixels up to the float rounding of another batch composition (+-1 level).
                self.assertLessEqual(float((online - got["image"]).abs().max()) * 127.5, 1.0 + 1e-4)
                self.assertEqual((got["label"], got["distance"], got["diag"]), (item["label"], item["distance"], item["diag"]))
                enhanced += not torch.equal(online, item["image"])
        self.assertGreater(enhanced, 0, "the test HQ-Net changed no crop")
        # Reopened: read back, not rebuilt.
        built = os.stat(memo.path).st_mtime_ns
        again = SrMemo(dataset, self.front, self.checkpoint, 2, log=None)
        self.assertEqual(again.path, memo.path)
        self.assertEqual(os.stat(again.path).st_mtime_ns, built)
        other = SrMemo(dataset, self.front, self.checkpoint, 1, log=None)
        self.assertNotEqual(other.path, memo.path)

    def test_memo_needs_a_crop_cache(self):
        dataset = GestureDataset(self.folder, "train", SIZE, with_edges=True)
        with self.assertRaises(ValueError):
            SrMemo(dataset, self.front, self.checkpoint, 1, log=None)


if __name__ == "__main__":
    unittest.main()
