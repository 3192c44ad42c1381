#!/usr/bin/python3
"""scripts/reference_pipeline.py (urgr_bench's speed reference): with a hand-stage models folder it runs
and times the hand stage on exactly the frames where the detector found a person, and it refuses a
missing or broken hand sidecar with a message naming the file, not a traceback.

  /usr/bin/python3 test/reference_pipeline_test.py"""
import json
import os
import shutil
import subprocess
import tempfile
import unittest

import cv2
import numpy as np
import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
from training.urgr_train.hand_models import build_hand_locator

MODELS = os.path.join(ROOT, "models")
DEMO_FRAMES = os.path.join(ROOT, "test", "fixtures", "demo", "frames")
# Demo frames with one person each (the shipped detector finds them); the black frame has nobody.
PERSON_FRAMES = ("frame_00000.jpg", "frame_00100.jpg")


def run_reference(models, source, frames):
    result = subprocess.run(["/usr/bin/python3", "-m", "scripts.reference_pipeline",
                             "--models", models, "--source", source, "--frames", str(frames), "--warmup", "0",
                             "--threads", "1"], capture_output=True, text=True, timeout=120, cwd=ROOT)
    return result.returncode, result.stdout, result.stderr


class ReferencePipelineTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="urgr-reference-test-")
        self.models = os.path.join(self.tmp, "models")
        os.makedirs(self.models)
        for name in ("person_detector.onnx", "person_detector.json", "hand_locator.onnx", "hand_classifier.onnx"):
            os.symlink(os.path.join(MODELS, name), os.path.join(self.models, name))
        # Checkpoints that exist on no machine: the run must not depend on the training runs being here.
        for name in ("hand_locator", "hand_classifier"):
            sidecar = self.read_sidecar(os.path.join(MODELS, name + ".json"))
            sidecar["training"]["checkpoint"] = os.path.join(self.tmp, "no-such-run", name + ".pt")
            self.write_sidecar(name, sidecar)
        self.frames = os.path.join(self.tmp, "frames")
        os.makedirs(self.frames)
        for i, name in enumerate(PERSON_FRAMES):
            shutil.copy(os.path.join(DEMO_FRAMES, name), os.path.join(self.frames, "frame_%d.jpg" % i))
        cv2.imwrite(os.path.join(self.frames, "frame_2.jpg"), np.zeros((480, 640, 3), np.uint8))

    def tearDown(self):
        shutil.rmtree(self.tmp)

    @staticmethod
    def read_sidecar(path):
        with open(path) as f:
            return json.load(f)

    def write_sidecar(self, name, sidecar):
        with open(os.path.join(self.models, name + ".json"), "w") as f:
            json.dump(sidecar, f)

    def check_refused(self, *words):
        rc, _, err = run_reference(self.models, self.frames, 3)
        self.assertNotEqual(rc, 0, err)
        self.assertNotIn("Traceback", err)
        for word in words:
            self.assertIn(word, err)

    def test_hand_stages_are_timed_on_the_frames_with_a_person(self):
        rc, out, err = run_reference(self.models, self.frames, 3)
        self.assertEqual(rc, 0, err)
        result = json.loads(out.strip().splitlines()[-1])
        stages = result["stages"]
        self.assertEqual(result["frames"], 3)
        self.assertEqual(result["frames_with_person"], len(PERSON_FRAMES))
        self.assertEqual(stages["detect"]["count"], 3, "one full-frame detector pass per frame")
        for stage in ("crop", "hand_loc", "hand_cls"):
            self.assertEqual(stages[stage]["count"], len(PERSON_FRAMES), stage)
            self.assertGreater(stages[stage]["median_ms"], 0, stage)
        self.assertNotIn("gvit", stages)
        self.assertGreater(result["fps"], 0)
        for net in ("hand_locator", "hand_classifier"):
            self.assertTrue(result["weights"][net].startswith("random"), result["weights"])

    def test_missing_classifier_sidecar_is_named(self):
        os.remove(os.path.join(self.models, "hand_classifier.json"))
        self.check_refused("hand_classifier.json", "missing")

    def test_corrupt_sidecar_is_named(self):
        with open(os.path.join(self.models, "hand_locator.json"), "w") as f:
            f.write('{"format": "urgr-model-sidecar", "input": ')
        self.check_refused(os.path.join(self.models, "hand_locator.json"), "cannot read")

    def test_sidecar_without_its_hand_crop_rule_is_named(self):
        sidecar = self.read_sidecar(os.path.join(self.models, "hand_classifier.json"))
        del sidecar["hand_crop"]
        self.write_sidecar("hand_classifier", sidecar)
        self.check_refused("hand_classifier.json", "hand_crop.side_over_box_height")

    def test_window_mean_centre_runs_and_an_unknown_centre_is_named(self):
        sidecar = self.read_sidecar(os.path.join(self.models, "hand_classifier.json"))
        sidecar["hand_crop"].update(centre="hand_locator_window_mean", window_radius=1)
        self.write_sidecar("hand_classifier", sidecar)
        rc, out, err = run_reference(self.models, self.frames, 3)
        self.assertEqual(rc, 0, err)
        self.assertEqual(json.loads(out.strip().splitlines()[-1])["stages"]["hand_cls"]["count"], len(PERSON_FRAMES))
        sidecar["hand_crop"]["centre"] = "hand_locator_centroid"
        self.write_sidecar("hand_classifier", sidecar)
        self.check_refused("hand_classifier.json", "hand_locator_centroid")

    def test_the_mirror_read_runs_and_a_bad_flag_is_named(self):
        sidecar = self.read_sidecar(os.path.join(self.models, "hand_classifier.json"))
        sidecar["hand_crop"]["locator_mirror_average"] = True
        self.write_sidecar("hand_classifier", sidecar)
        rc, out, err = run_reference(self.models, self.frames, 3)
        self.assertEqual(rc, 0, err)
        self.assertEqual(json.loads(out.strip().splitlines()[-1])["stages"]["hand_loc"]["count"], len(PERSON_FRAMES))
        sidecar["hand_crop"]["locator_mirror_average"] = "yes"
        self.write_sidecar("hand_classifier", sidecar)
        self.check_refused("hand_classifier.json", "locator_mirror_average")

    def test_checkpoint_of_another_net_is_refused(self):
        sidecar = self.read_sidecar(os.path.join(self.models, "hand_locator.json"))
        sidecar["architecture"]["deep_channels"] = [48, 64]
        wrong = os.path.join(self.tmp, "wrong.pt")
        torch.save({"model": build_hand_locator().state_dict()}, wrong)
        sidecar["training"]["checkpoint"] = wrong
        self.write_sidecar("hand_locator", sidecar)
        self.check_refused(wrong, "does not fit")


if __name__ == "__main__":
    unittest.main()
