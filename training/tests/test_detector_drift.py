"""detector_drift's shrunk frames: the person lands at the frame's centre at the asked height, the
labelled box follows the image exactly, and a match needs IoU >= 0.3."""
import unittest

import numpy as np

from training.tools import detector_drift


class ShrunkFrameTest(unittest.TestCase):
    def test_the_box_is_the_asked_height_at_the_frame_centre_and_holds_the_same_pixels(self):
        image = np.zeros((400, 600, 3), np.uint8)
        image[:] = (10, 20, 30)
        box = [100, 50, 80, 200]  # a white person-sized block
        image[50:250, 100:180] = 255
        frame, shrunk = detector_drift.shrunk_frame(image, box, 50)
        self.assertEqual(frame.shape, (480, 640, 3))
        self.assertAlmostEqual(shrunk[3], 50, delta=0.5)
        self.assertAlmostEqual(shrunk[0] + shrunk[2] / 2, 320, delta=1)
        self.assertAlmostEqual(shrunk[1] + shrunk[3] / 2, 240, delta=1)
        x, y, w, h = (int(round(v)) for v in shrunk)
        self.assertTrue(np.all(frame[y + 2:y + h - 2, x + 2:x + w - 2] == 255), "the block is inside the box")
        # Outside the pasted image: its mean colour.
        self.assertEqual(tuple(frame[0, 0]), tuple(image.reshape(-1, 3).mean(axis=0).round().astype(np.uint8)))
        # The block's own pixels: the box holds the block, not more.
        white = np.argwhere(frame[..., 0] == 255)
        self.assertGreaterEqual(white[:, 0].min(), y - 1)
        self.assertLessEqual(white[:, 0].max(), y + h)

    def test_a_person_is_found_only_by_a_box_overlapping_enough(self):
        box = [100, 100, 20, 50]
        self.assertTrue(detector_drift.found([{"box": [101, 102, 20, 48]}], box))
        self.assertFalse(detector_drift.found([{"box": [115, 100, 20, 50]}], box))  # IoU 0.14
        self.assertFalse(detector_drift.found([], box))
        self.assertAlmostEqual(detector_drift.box_iou(box, box), 1.0)
        self.assertEqual(detector_drift.box_iou(box, [0, 0, 0, 0]), 0.0)


if __name__ == "__main__":
    unittest.main()
