"""Dataset format: parsing errors name file and line, splits, deterministic augmentation, HQ-Net pairs."""
import json
import os
import shutil
import tempfile
import unittest

import torch

HERE = os.path.dirname(os.path.abspath(__file__))
from tiny_dataset import generate
from training.urgr_train.crop import crop_rect
from training.urgr_train.dataset import GestureDataset, HQPairDataset, distance_bin, hr_region, read_labels


class DatasetTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.folder = tempfile.mkdtemp(prefix="urgr_dataset_test_")
        generate(cls.folder, per_class=4, seed=3)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.folder, ignore_errors=True)

    def write_labels(self, lines):
        folder = tempfile.mkdtemp(prefix="urgr_bad_labels_")
        self.addCleanup(shutil.rmtree, folder, ignore_errors=True)
        with open(os.path.join(folder, "labels.jsonl"), "w") as f:
            f.write("\n".join(lines) + "\n")
        return folder

    def test_bad_records_name_file_and_line(self):
        good = {"image": "a.png", "gesture": "stop", "distance_m": 3.0, "person_box": [1, 2, 3, 4]}
        cases = [("{not json", "not JSON"),
                 (json.dumps({**good, "gesture": "wave"}), "unknown gesture"),
                 (json.dumps({k: v for k, v in good.items() if k != "distance_m"}), "missing keys"),
                 (json.dumps({**good, "person_box": [1, 2, 0, 4]}), "person_box"),
                 (json.dumps({**good, "person_box": None}), "person_box is null"),
                 (json.dumps({**good, "person_box": ["a", 2, 3, 4]}), "person_box"),
                 (json.dumps({**good, "distance_m": "far"}), "distance_m")]
        for line, message in cases:
            folder = self.write_labels([json.dumps(good), line])
            with self.assertRaises(ValueError) as ctx:
                read_labels(folder)
            self.assertIn(message, str(ctx.exception))
            self.assertIn("labels.jsonl:2", str(ctx.exception))
        empty = tempfile.mkdtemp()
        self.addCleanup(shutil.rmtree, empty, ignore_errors=True)
        with self.assertRaises(FileNotFoundError):
            read_labels(empty)

    def test_missing_image_is_named(self):
        folder = self.write_labels([json.dumps({"image": "nope.png", "gesture": "stop", "distance_m": 3.0,
                                                "person_box": [1, 2, 3, 4], "split": "train"})])
        with self.assertRaises(ValueError) as ctx:
            GestureDataset(folder, "train", 32)[0]
        self.assertIn("nope.png", str(ctx.exception))

    def test_splits_and_deterministic_augmentation(self):
        train = GestureDataset(self.folder, "train", 32, augment=True, seed=5)
        val = GestureDataset(self.folder, "val", 32)
        self.assertEqual(len(train) + len(val), 24)
        again = GestureDataset(self.folder, "train", 32, augment=True, seed=5)
        self.assertTrue(torch.equal(train[3]["image"], again[3]["image"]))
        other_epoch = GestureDataset(self.folder, "train", 32, augment=True, seed=5)
        other_epoch.set_epoch(1)
        self.assertFalse(all(torch.equal(train[i]["image"], other_epoch[i]["image"]) for i in range(len(train))))
        plain = GestureDataset(self.folder, "train", 32)
        self.assertTrue(torch.equal(plain[0]["image"], GestureDataset(self.folder, "train", 32)[0]["image"]))

    def test_hq_pairs_use_hr_image_or_degradation(self):
        pairs = HQPairDataset(self.folder, "all", 32)
        kinds = {pairs[i]["kind"] for i in range(len(pairs))}
        self.assertEqual(kinds, {"hr", "degraded"})
        for i in range(len(pairs)):
            item = pairs[i]
            self.assertEqual(tuple(item["input"].shape), (3, 32, 32))
            self.assertEqual(tuple(item["edges"].shape), (1, 32, 32))
            if item["kind"] == "degraded":
                self.assertTrue(2.0 <= item["distance"] <= 8.0)

    def test_hr_crop_maps_the_crop_into_hr_pixels(self):
        import numpy as np
        hr = np.arange(256 * 256 * 3, dtype=np.uint32).reshape(256, 256, 3).astype(np.uint8)
        box = [212, 192, 17, 41]
        rect = list(crop_rect(box, 640, 480, 6.5))
        record = {"person_box": box, "hr_crop": rect}
        self.assertEqual(hr_region(hr, record, (480, 640, 3), 6.5).shape, hr.shape)  # same rule: whole image
        # A larger a gives a smaller crop: a centred sub-region of the hr image.
        part = hr_region(hr, record, (480, 640, 3), 13.0)
        self.assertLess(part.shape[0], 256)
        self.assertLess(part.shape[1], 256)
        with self.assertRaises(ValueError):
            hr_region(hr, {"person_box": box, "hr_crop": [500, 400, 10, 10]}, (480, 640, 3), 6.5)
        self.assertEqual(hr_region(hr, {"person_box": box}, (480, 640, 3), 6.5).shape, hr.shape)

    def test_distance_bins(self):
        self.assertEqual(distance_bin(2.0), "2-5")
        self.assertEqual(distance_bin(24.99), "20-25")
        self.assertEqual(distance_bin(28.0), "25-28")
        self.assertEqual(distance_bin(1.0), "other")
        self.assertEqual(distance_bin(float("nan")), "unknown")


if __name__ == "__main__":
    unittest.main()
