"""urgr_train/pose_maps.py: the body pose as maps in the person crop's pixels."""
import unittest

import numpy as np

from training.urgr_train.crop import crop_rect
from training.urgr_train.pose_maps import keypoint_maps, mirrored_order

NAMES = ["nose", "left_wrist", "right_wrist"]
BOX = [300.0, 100.0, 40.0, 100.0]  # a person 100 px tall in a 640 x 480 frame
FRAME = (640, 480)
SIZE, A = 96, 6.5


def peak(map_):
    row, col = np.unravel_index(int(np.argmax(map_)), map_.shape)
    return col, row


class PoseMapsTest(unittest.TestCase):
    def crop_pixel(self, x, y):
        """The crop-input pixel holding frame point (x, y) (the crop rule's rectangle, stretched)."""
        x0, y0, w, h = crop_rect(BOX, *FRAME, A)
        return int((x - x0) * SIZE / w), int((y - y0) * SIZE / h)

    def test_each_keypoint_peaks_where_the_crop_shows_it_scaled_by_its_score(self):
        keypoints = [[321.2, 110, 0.9], [305, 140, 0.5], [338, 190, 1.0]]  # none on a pixel edge of the crop
        maps = keypoint_maps(keypoints, BOX, FRAME, SIZE, A, NAMES)
        self.assertEqual(maps.shape, (3, SIZE, SIZE))
        for k, (x, y, score) in enumerate(keypoints):
            self.assertEqual(peak(maps[k]), self.crop_pixel(x, y), NAMES[k])
            self.assertAlmostEqual(float(maps[k].max()), score, delta=0.25 * score)
        self.assertLess(float(maps[1].max()), float(maps[2].max()), "a less certain keypoint draws fainter")

    def test_a_mirrored_crop_mirrors_the_maps_and_swaps_left_and_right(self):
        keypoints = [[320, 110, 0.9], [305, 140, 0.5], [338, 190, 1.0]]
        plain = keypoint_maps(keypoints, BOX, FRAME, SIZE, A, NAMES)
        mirrored = keypoint_maps(keypoints, BOX, FRAME, SIZE, A, NAMES, flip=True)
        np.testing.assert_allclose(mirrored[0], plain[0][:, ::-1], atol=1e-6)
        np.testing.assert_allclose(mirrored[1], plain[2][:, ::-1], atol=1e-6)  # the right wrist, mirrored
        np.testing.assert_allclose(mirrored[2], plain[1][:, ::-1], atol=1e-6)
        self.assertEqual(mirrored_order(NAMES), [0, 2, 1])

    def test_missing_or_unscored_keypoints_draw_nothing_and_bad_shapes_are_errors(self):
        keypoints = [[np.nan, np.nan, np.nan], [305, 140, 0.0], [338, 190, 1.0]]
        maps = keypoint_maps(keypoints, BOX, FRAME, SIZE, A, NAMES)
        self.assertEqual(float(maps[0].max()), 0.0)
        self.assertEqual(float(maps[1].max()), 0.0)
        self.assertGreater(float(maps[2].max()), 0.5)
        with self.assertRaises(ValueError):
            keypoint_maps([[1, 2, 3]], BOX, FRAME, SIZE, A, NAMES)


if __name__ == "__main__":
    unittest.main()
