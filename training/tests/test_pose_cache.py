"""urgr_train.pose_cache / training.cache_pose: the frozen pose net's keypoints once per record,
equal to running it, resumed without recomputing, tied to the model file."""
import contextlib
import io
import os
import shutil
import tempfile
import unittest

import cv2
import numpy as np

from training import cache_pose
from training.tests import tiny_dataset
from training.urgr_train import pose_cache
from training.urgr_train.dataset import read_labels


class PoseCacheTest(unittest.TestCase):
    def test_the_cache_holds_what_the_pose_net_reads_and_resumes(self):
        tmp = tempfile.mkdtemp(prefix="urgr_pose_cache_")
        try:
            tiny_dataset.generate(tmp, per_class=1, seed=3)
            records = read_labels(tmp)
            # One record whose box lies outside its frame: no crop, NaN keypoints.
            records.append(dict(records[0], image=records[0]["image"] + ".copy.png", person_box=[500, 500, 10, 10]))
            shutil.copyfile(os.path.join(tmp, records[0]["image"]), os.path.join(tmp, records[-1]["image"]))
            logs = []
            path, computed = pose_cache.build(tmp, records[:3], save_every=2, log=logs.append)
            self.assertEqual(computed, 3)
            self.assertTrue(os.path.basename(path).startswith("pose_"))
            path, computed = pose_cache.build(tmp, records, save_every=2, log=logs.append)
            self.assertEqual(computed, len(records) - 3, "the first three were kept")
            cached = pose_cache.load(tmp)
            self.assertEqual(set(cached), {r["image"] for r in records})
            bases = {id(v.base) for v in cached.values()}
            self.assertEqual(len(bases), 1, "one array for the whole cache, not a copy of it per record")
            self.assertIn(".npz", os.path.basename(path))
            self.assertIn("_crop", os.path.basename(path), "named by the crop too")
            net = pose_cache.PoseNet()
            for record in records[:-1]:
                image = cv2.imread(os.path.join(tmp, record["image"]), cv2.IMREAD_COLOR)
                found = net(image, record["person_box"])
                expected = np.array([found[name] for name in net.names], np.float32)
                np.testing.assert_allclose(cached[record["image"]], expected, rtol=0, atol=1e-4)
            self.assertTrue(np.isnan(cached[records[-1]["image"]]).all(), "a box outside the frame: no pose")
            with contextlib.redirect_stdout(io.StringIO()) as out:
                self.assertEqual(cache_pose.main(["--data", tmp]), 0)
            self.assertIn("0 computed", out.getvalue(), "the CLI finds everything cached")
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    unittest.main()
