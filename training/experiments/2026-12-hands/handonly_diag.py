#!/usr/bin/python3
"""Diagnostic (session 4): accuracy of a hand classifier's heads apart (hand-only; person-only, which
means something for --fusion sum only) and together on val, per distance bin, at the located and at
the labelled hand centres. The hand crop (side, input size) is the classifier checkpoint's own.
Usage: handonly_diag.py LOCATOR.pt CLASSIFIER.pt DATA CACHE [WINDOW_RADIUS]
WINDOW_RADIUS (default: the classifier's own rule): the located centre's window, hand_dataset.heat_peak_point."""
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from urgr_train.dataset import DISTANCE_BINS, distance_bin  # noqa: E402
from urgr_train.engine import validation_loader  # noqa: E402
from urgr_train.hand_dataset import HandClassifierDataset, hand_centre, window_radius_of  # noqa: E402
from urgr_train.hand_stage import classifier_dataset, load_hand_checkpoint  # noqa: E402


def predictions(classifier, dataset):
    """[N, 4]: arg-max of the logits, of the hand head, of the rest (logits - hand head), label."""
    rows = []
    with torch.no_grad():
        for batch in validation_loader(dataset, 64, 0):
            logits, hand = classifier(batch["hand"], batch["features"], with_aux=True)
            rows.append(torch.stack([logits.argmax(1), hand.argmax(1), (logits - hand).argmax(1), batch["label"]], 1))
    return torch.cat(rows).numpy()


def main(locator_path, classifier_path, data, cache, window_radius=None):
    torch.set_num_threads(1)
    locator, _ = load_hand_checkpoint(locator_path, "hand_locator")
    classifier, state = load_hand_checkpoint(classifier_path, "hand_classifier")
    size, side = state["config"]["image_size"], state["hand_crop"]["side_over_box_height"]
    located_set, located = classifier_dataset(data, "val", locator, size, side, a=6.5, cache_dir=cache,
                                             window_radius=(window_radius_of(state["hand_crop"]) if window_radius is None
                                                            else int(window_radius)))
    records = located_set.records
    def labelled_or_located(i, record):
        # A labelled hand past the frame's edge (an arm the frame cuts) has no crop: the located one
        # stands in, as in training (HandClassifierDataset.hand_square).
        true = hand_centre(record)
        camera = record.get("camera") or {}
        inside = true is not None and 0 <= true[0] < camera.get("width", 640) and 0 <= true[1] < camera.get("height", 480)
        return true if inside else located[0][i].tolist()

    labelled = np.array([labelled_or_located(i, r) for i, r in enumerate(records)])
    labelled_set = HandClassifierDataset(data, "val", size, side, (labelled, located[1]), a=6.5, records=records,
                                         cache_dir=cache)
    bins = np.array([distance_bin(r["distance_m"]) for r in records], dtype=object)
    for name, dataset in (("located", located_set), ("labelled", labelled_set)):
        rows = predictions(classifier, dataset)
        right = rows[:, :3] == rows[:, 3:4]
        print(f"{name} all: full {right[:, 0].mean():.3f} hand-only {right[:, 1].mean():.3f} "
              f"person-only {right[:, 2].mean():.3f}")
        for low, high in DISTANCE_BINS:
            m = bins == f"{low}-{high}"
            print(f"  {low}-{high} m n={m.sum()} full {right[m, 0].mean():.3f} hand {right[m, 1].mean():.3f} "
                  f"person {right[m, 2].mean():.3f}")


if __name__ == "__main__":
    if len(sys.argv) not in (5, 6):
        raise SystemExit(__doc__)
    main(*sys.argv[1:])
