"""The hand stage end to end in PyTorch, as the runtime runs it: locator on the person crop ->
arg-max cell -> hand crop of the frame -> classifier. Shared by train_hand.py and evaluate.py."""
import math
import os

import numpy as np
import torch
import torch.nn.functional as F

from . import GESTURES
from .engine import load_checkpoint, validation_loader
from .hand_dataset import HandClassifierDataset, HandLocatorDataset, hand_centre, heat_peak_point, mirror_heatmap
from .hand_models import build_hand_classifier, build_hand_locator
from .onnx_import import checkpoint_from_onnx, is_onnx
from .preprocess import to_tensor
from .sr import trained_front

# A located hand counts as found when its centre is within this fraction of the hand crop's side of
# the labelled centre: the hand (0.08-0.15 x box height) then lies wholly inside the 0.28 crop.
HIT_RADIUS = 0.25


def load_hand_checkpoint(path, task):
    """(eval-mode net, checkpoint dict) of a train_hand.py checkpoint of `task`, or of an exported
    model (`.onnx` with its sidecar, e.g. models/hand_locator.onnx; onnx_import)."""
    if is_onnx(path):
        return checkpoint_from_onnx(path, task)
    state = load_checkpoint(path)
    if state.get("task") != task:
        raise SystemExit(f"{path}: a {state.get('task')!r} checkpoint, expected {task!r}")
    build = build_hand_locator if task == "hand_locator" else build_hand_classifier
    net = build(**state["config"])
    net.load_state_dict(state["model"])
    return net.eval(), state


# The check that a hand classifier runs with the locator it was fused for (it reads that locator's
# features, and another locator's mean nothing to it though their count may match): the classifier's
# sidecar records the locator's features on a probe image that both sides can draw, and urgr::HandStage
# refuses a locator whose features on it differ (urgr_train and C++: the same pattern and rule).
PROBE_PATTERN = "urgr_probe_v1"
PROBE_RULE = ("BGR 8-bit image at the locator's input size, pixel (x, y) channel c (0 = B, 1 = G, 2 = R) = "
              "(3x + 5y + 80c) mod 256; the locator read once (no mirror read); the pair fits when every "
              "feature is within tolerance x max(1, max |recorded feature|) of the recorded one")
# Export and OpenCV agree within ~1e-5 on these nets; two locators (even one fine-tuned from the
# other) differ by far more.
PROBE_TOLERANCE = 1e-3


def probe_image(size):
    """The PROBE_PATTERN image, size x size x 3 uint8 BGR."""
    y, x, c = np.meshgrid(np.arange(size), np.arange(size), np.arange(3), indexing="ij")
    return ((3 * x + 5 * y + 80 * c) % 256).astype(np.uint8)


@torch.no_grad()
def locator_probe(locator):
    """The sidecar block `inputs.person_features.locator_probe` for a classifier fused for `locator`."""
    was_training = locator.training
    features = locator.eval()(to_tensor(probe_image(locator.image_size))[None])[2][0]
    locator.train(was_training)  # eval-mode features (BatchNorm statistics), the caller's mode kept
    return {"pattern": PROBE_PATTERN, "rule": PROBE_RULE, "tolerance": PROBE_TOLERANCE,
            "features": [float(f"{v:.7g}") for v in features.tolist()]}


def probe_difference(locator, probe):
    """(max |feature - recorded|, the allowed difference) of `locator` on a recorded probe."""
    if probe.get("pattern") != PROBE_PATTERN:
        raise SystemExit(f"locator probe: unknown pattern {probe.get('pattern')!r} (this code draws {PROBE_PATTERN!r})")
    recorded = torch.tensor(probe["features"], dtype=torch.float64)
    now = torch.tensor(locator_probe(locator)["features"], dtype=torch.float64)
    if now.shape != recorded.shape:
        return math.inf, 0.0
    allowed = probe["tolerance"] * max(1.0, recorded.abs().max().item())
    return (now - recorded).abs().max().item(), allowed


def locator_record(locator, locator_state, locator_path):
    """The `locator` block of a hand classifier checkpoint: which locator's features it was trained
    or fused on (export_onnx.py writes it to the sidecar, the probe where the runtime checks it)."""
    return {"checkpoint": os.path.abspath(locator_path), "epoch": locator_state.get("epoch"),
            "val": locator_state.get("val"), "config": locator_state["config"],
            "sr_front": trained_front(locator_state), "probe": locator_probe(locator)}


def check_locator_pair(locator, classifier_state, locator_path, classifier_path):
    """Refuses (SystemExit) a locator whose features on the classifier's recorded probe differ from
    those it was fused for. Returns False (nothing checked) for classifiers that predate the probe."""
    probe = (classifier_state.get("locator") or {}).get("probe")
    if probe is None:
        return False
    difference, allowed = probe_difference(locator, probe)
    if not difference <= allowed:
        raise SystemExit(f"{classifier_path} was fused for another hand locator than {locator_path}: on the probe "
                         f"image their features differ by {difference:.3g} (allowed {allowed:.3g}); fuse the "
                         f"classifier for this locator (fuse_hand.py --locator {locator_path})")
    return True


@torch.no_grad()
def run_locator(locator, images, mirror_average=False):
    """(heat map logits, guess logits, features) of the locator on [B,3,S,S] person crops; with
    `mirror_average` the mean of those on the crops and on their mirror images (the heat map
    mirrored back). The locator was trained with mirrored crops and the classes do not change under
    a mirror, so the two reads are two views of one person; their mean is ~1.5 points better on val
    (models/README.md). features and the guess average alike: the guess is a linear map of them."""
    if not mirror_average:
        return locator(images)
    n = images.shape[0]
    heat, guess, features = locator(torch.cat([images, torch.flip(images, [3])]))  # one batch, as the C++ runs it
    heat = (heat[:n] + mirror_heatmap(heat[n:], locator.grid)) / 2
    return heat, (guess[:n] + guess[n:]) / 2, (features[:n] + features[n:]) / 2


def locate(locator, dataset, batch_size=64, window_radius=0, enhance=None, mirror_average=False):
    """(centres [N, 2] frame pixels, features [N, F], peak probability [N], person logits [N, 6]) of
    the locator on the unaugmented person crops of a HandLocatorDataset, in record order; the centre
    by heat_peak_point's rule with `window_radius` (0: the arg-max cell's centre). `enhance`
    (images [B,3,S,S], record indices [B]) -> images puts an SR front before the locator, as
    urgr::Recognizer does when it has an HQ-Net. `mirror_average`: run_locator's."""
    centres, features, peaks, logits = [], [], [], []
    for batch in validation_loader(dataset, batch_size, 0):
        images = batch["image"] if enhance is None else enhance(batch["image"], batch["index"])
        heat, guess, feat = run_locator(locator, images, mirror_average)
        for k in range(heat.shape[0]):
            centres.append(heat_peak_point(heat[k], batch["rect"][k].tolist(), locator.grid, window_radius))
        features.append(feat)
        peaks.append(F.softmax(heat, 1).max(1).values)
        logits.append(guess)
    return torch.tensor(centres, dtype=torch.float64), torch.cat(features), torch.cat(peaks), torch.cat(logits)


def hit_rate(records, centres, side_over_box_height):
    """Share of records with a labelled hand whose located centre is within HIT_RADIUS x the hand
    crop's side of it."""
    hits, total = 0, 0
    for record, c in zip(records, centres.tolist()):
        true = hand_centre(record)
        if true is None:
            continue
        total += 1
        radius = HIT_RADIUS * side_over_box_height * record["person_box"][3]
        hits += math.hypot(c[0] - true[0], c[1] - true[1]) <= radius
    return hits / max(1, total)


def locator_scores(locator, dataset, side_over_box_height, enhance=None, mirror_average=False):
    """The locator's validation scores on a HandLocatorDataset: `metric` (hit_rate: the one that picks
    train_hand.py's best epoch), `loss` (cross-entropy of the person-crop guess) and
    `person_crop_accuracy` (that guess's accuracy). `enhance`, `mirror_average`: locate's."""
    centres, _, _, logits = locate(locator, dataset, enhance=enhance, mirror_average=mirror_average)
    labels = torch.tensor([GESTURES.index(r["gesture"]) for r in dataset.records])
    return {"loss": F.cross_entropy(logits, labels).item(),
            "metric": hit_rate(dataset.records, centres, side_over_box_height),
            "person_crop_accuracy": (logits.argmax(1) == labels).float().mean().item()}


def classifier_dataset(data, split, locator, hand_size, hand_side, a, cache_dir, augment=False, seed=0,
                       window_radius=0, interpolation="runtime", enhance=None, records=None, mirror_average=False,
                       **options):
    """(HandClassifierDataset on the locator's predictions for `split`, locator outputs of `locate`).
    `interpolation` and `enhance` change only the locator's person crop (the SR ablation), never the
    hand crop, which the runtime cuts from the frame."""
    person = HandLocatorDataset(data, split, locator.image_size, locator.grid, a=a, cache_dir=cache_dir,
                                interpolation=interpolation, records=records)
    located = locate(locator, person, window_radius=window_radius, enhance=enhance, mirror_average=mirror_average)
    dataset = HandClassifierDataset(data, split, hand_size, hand_side, (located[0].numpy(), located[1]), a=a,
                                    augment=augment, seed=seed, records=person.records, cache_dir=cache_dir, **options)
    return dataset, located
