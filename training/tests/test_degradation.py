"""The paper's degradation and the Canny input: deterministic, exact OpenCV steps, bad input refused."""
import unittest

import cv2
import numpy as np

from training.urgr_train.degradation import degrade
from training.urgr_train.preprocess import canny_edges, requantise, to_tensor


def scene(seed=0):
    rng = np.random.default_rng(seed)
    image = np.full((96, 96, 3), 90, np.uint8)
    cv2.rectangle(image, (20, 10), (60, 90), (30, 160, 220), -1)
    cv2.circle(image, (40, 20), 9, (200, 200, 200), -1)
    return np.clip(image + rng.integers(-8, 8, image.shape), 0, 255).astype(np.uint8)


class DegradationTest(unittest.TestCase):
    def test_deterministic(self):
        a, b = degrade(scene(), 25), degrade(scene(), 25)
        self.assertTrue(np.array_equal(a, b))

    def test_is_the_three_opencv_steps(self):
        image = scene(1)
        smoothed = cv2.GaussianBlur(image, (5, 5), 0)
        sharpened = cv2.filter2D(smoothed, -1, np.array([[0, -1, 0], [-1, 5, -1], [0, -1, 0]], np.float32))
        ok, buf = cv2.imencode(".jpg", sharpened, [cv2.IMWRITE_JPEG_QUALITY, 15])
        self.assertTrue(np.array_equal(degrade(image, 15), cv2.imdecode(buf, cv2.IMREAD_COLOR)))

    def test_lower_quality_loses_more(self):
        image = scene(2)
        err = [np.abs(degrade(image, q).astype(int) - image).mean() for q in (90, 10)]
        self.assertLess(err[0], err[1])
        self.assertEqual(degrade(image, 50).shape, image.shape)

    def test_rejects_bad_input(self):
        with self.assertRaises(ValueError):
            degrade(np.zeros((10, 10), np.uint8))
        with self.assertRaises(ValueError):
            degrade(np.zeros((10, 10, 3), np.float32))
        with self.assertRaises(ValueError):
            degrade(scene(), 0)


class PreprocessTest(unittest.TestCase):
    def test_canny_is_binary_and_finds_edges(self):
        edges = canny_edges(scene())
        self.assertEqual(set(np.unique(edges)).issubset({0.0, 1.0}), True)
        self.assertGreater(edges.sum(), 50)

    def test_normalisation_round_trip(self):
        image = scene(3)
        t = to_tensor(image)
        self.assertAlmostEqual(float(t.min()), image.min() / 127.5 - 1, places=5)
        self.assertTrue(np.allclose(requantise(t).numpy(), t.numpy(), atol=1e-6))


if __name__ == "__main__":
    unittest.main()
