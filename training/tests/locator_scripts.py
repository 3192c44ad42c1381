"""A base for the tests of the scripts that join hand locators (soup_locator.py, ensemble_locators.py):
a tiny dataset with hand boxes for their val checks, and locator checkpoints in train_hand.py's format."""
import os
import shutil
import tempfile
import unittest

import torch

from test_export_hand import LOCATOR
from test_hand import add_hand_boxes
from tiny_dataset import generate
from training.urgr_train import GESTURES


class LocatorScriptCase(unittest.TestCase):
    PREFIX = "urgr_locator_script_test_"
    DATA_SEED = 4

    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix=cls.PREFIX)
        cls.data = os.path.join(cls.dir, "data")
        generate(cls.data, per_class=4, seed=cls.DATA_SEED)
        add_hand_boxes(cls.data)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dir, ignore_errors=True)

    def checkpoint(self, name, net, config=LOCATOR, sr_front=None):
        """DIR/name.pt: `net` as a train_hand.py locator checkpoint (with an optimiser state, which the
        scripts must not carry into what they write)."""
        path = os.path.join(self.dir, f"{name}.pt")
        torch.save({"task": "hand_locator", "kind": "hand_locator", "config": config, "model": net.state_dict(),
                    "classes": list(GESTURES), "sr_front": sr_front or {"model": "none"}, "args": {"crop_a": 6.5},
                    "epoch": 3, "step": 30, "val": {"metric": 0.5}, "optimiser": {"state": "dropped"}}, path)
        return path
