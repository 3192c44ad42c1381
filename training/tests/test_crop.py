"""Crop rule: margin diag/a on every side, outward rounding, clamping, errors."""
import math
import unittest

import numpy as np

from training.urgr_train.crop import crop_person, crop_rect, resize


class CropRuleTest(unittest.TestCase):
    def test_margin_on_every_side(self):
        # box 30x40: diag 50, a 5 -> margin 10 on every side.
        self.assertEqual(crop_rect([100, 100, 30, 40], 640, 480, a=5.0), (90, 90, 50, 60))

    def test_rounds_outward(self):
        x0, y0, w, h = crop_rect([100.5, 100.5, 30, 40], 640, 480, a=6.5)
        margin = 50 / 6.5
        self.assertEqual((x0, y0), (math.floor(100.5 - margin), math.floor(100.5 - margin)))
        self.assertEqual(x0 + w, math.ceil(130.5 + margin))
        self.assertEqual(y0 + h, math.ceil(140.5 + margin))

    def test_clamps_to_frame(self):
        self.assertEqual(crop_rect([0, 0, 30, 40], 640, 480, a=5.0), (0, 0, 40, 50))
        self.assertEqual(crop_rect([620, 450, 30, 40], 640, 480, a=5.0), (610, 440, 30, 40))
        # A box larger than the frame is the whole frame.
        self.assertEqual(crop_rect([-50, -50, 800, 600], 640, 480), (0, 0, 640, 480))

    def test_rejects_bad_input(self):
        for box in ([0, 0, 0, 10], [0, 0, 10, -1], [0, 0, float("nan"), 10], [1, 2, 3]):
            with self.assertRaises(ValueError, msg=str(box)):
                crop_rect(box, 640, 480)
        with self.assertRaises(ValueError):
            crop_rect([10, 10, 10, 10], 640, 480, a=0)
        with self.assertRaises(ValueError):  # entirely outside the frame
            crop_rect([1000, 1000, 10, 10], 640, 480)
        with self.assertRaises(ValueError):
            crop_person(np.zeros((0, 0, 3), np.uint8), [0, 0, 5, 5], 32, 32)

    def test_crop_person_stretches_to_size(self):
        frame = np.random.default_rng(0).integers(0, 255, (480, 640, 3), dtype=np.uint8)
        out = crop_person(frame, [300, 100, 40, 120], 96, 64)
        self.assertEqual(out.shape, (64, 96, 3))

    def test_runtime_interpolation_matches_core_rule(self):
        image = np.random.default_rng(1).integers(0, 255, (50, 40, 3), dtype=np.uint8)
        import cv2
        self.assertTrue(np.array_equal(resize(image, 20, 25), cv2.resize(image, (20, 25), interpolation=cv2.INTER_AREA)))
        # growing in either direction -> bilinear
        self.assertTrue(np.array_equal(resize(image, 96, 25), cv2.resize(image, (96, 25), interpolation=cv2.INTER_LINEAR)))


if __name__ == "__main__":
    unittest.main()
