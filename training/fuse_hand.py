#!/usr/bin/python3
"""Join a hand-only classifier and a hand locator into one hand classifier by late fusion
(hand_models.FUSIONS "late"; training/README.md 'Hand stage'):

    logits = locator guess(features) + w x hand-only head(hand crop)

the sum of the two nets' log-softmaxes up to a per-sample constant, so the product of the two
experts' probabilities. The weight w is chosen on the validation split, at the centres the runtime
uses (the hand net's own centre rule), from --weights; the test split is never read here.

  /usr/bin/python3 -m training.fuse_hand --hand runs/hand_only/best.pt --locator runs/hand_locator/best.pt \
      --data DATASET --cache CACHE --out runs/hand_fused

--hand: a train_hand.py classifier checkpoint with a single linear hand-only head: --fusion concat with
--aux-weight > 0 (its auxiliary head; train it with --feature-drop 1.0 so that head is the hand crop
alone), or a "late" one. Writes OUT/best.pt in train_hand.py's checkpoint format, which evaluate.py
and export_onnx.py read like any other hand classifier."""
import argparse
import os

import torch
import torch.nn.functional as F

from training.urgr_train import GESTURES, engine
from training.urgr_train.hand_dataset import HandLocatorDataset, window_radius_of
from training.urgr_train.hand_models import build_hand_classifier
from training.urgr_train.hand_stage import classifier_dataset, load_hand_checkpoint, locator_record
from training.urgr_train.onnx_tools import sha256_of
from training.urgr_train.sr import build_front, dataset_description, trained_front
from training.urgr_train.paths import portable_path


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=engine.HelpFormatter)
    parser.add_argument("--hand", required=True, help="hand-only classifier checkpoint (train_hand.py --stage classifier)")
    parser.add_argument("--locator", required=True, help="hand locator checkpoint: its person-crop guess and centres")
    parser.add_argument("--data", required=True, help="dataset folder (its val split chooses the weight)")
    parser.add_argument("--cache", help="crop cache folder (as train_hand.py)")
    parser.add_argument("--val-split", default="val")
    parser.add_argument("--crop-a", type=float, default=6.5, help="the person crop rule's a")
    parser.add_argument("--weights", type=engine.float_list, default=[0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0],
                        help="hand-head weights tried on val; the best is kept (the smallest of equals)")
    parser.add_argument("--mirror-average", action="store_true",
                        help="read the locator as the mean of the person crop and its mirror image (written to "
                             "the classifier's hand_crop block, so the runtime does the same)")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", required=True, help="folder for best.pt")
    return parser.parse_args(argv)


def hand_only_head(state, path):
    """(trunk state dict, head weight, head bias) of a checkpoint with a single linear hand-only head."""
    config, weights = state["config"], state["model"]
    fusion = config.get("fusion", "concat")
    if fusion == "late" or (fusion == "concat" and config.get("aux_head")):
        trunk = {k[len("trunk."):]: v for k, v in weights.items() if k.startswith("trunk.")}
        return trunk, weights["hand_head.weight"], weights["hand_head.bias"]
    raise SystemExit(f"fuse_hand: {path} has no single linear hand-only head (fusion {fusion!r}, aux_head "
                     f"{config.get('aux_head')}); train it with --fusion concat --aux-weight 1 --feature-drop 1")


@torch.no_grad()
def val_logits(model, dataset):
    """(full logits, hand-only logits, labels) of a late/concat classifier over a dataset."""
    full, hand, labels = [], [], []
    for batch in engine.validation_loader(dataset, 64, 0):
        logits, hand_logits = model(batch["hand"], batch["features"], with_aux=True)
        full.append(logits)
        hand.append(hand_logits)
        labels.append(batch["label"])
    return torch.cat(full), torch.cat(hand), torch.cat(labels)


def main(argv=None):
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    locator, loc_state = load_hand_checkpoint(args.locator, "hand_locator")
    hand_net, hand_state = load_hand_checkpoint(args.hand, "hand_classifier")
    trunk, head_weight, head_bias = hand_only_head(hand_state, args.hand)
    # The hand net's own crop rule, read the way this fusion is chosen (and the runtime will read it).
    hand_crop = dict(hand_state["hand_crop"], locator_mirror_average=args.mirror_average)
    radius = window_radius_of(hand_crop)
    # The locator is read behind the SR front it was trained behind (train_hand.py --sr-model).
    records = HandLocatorDataset.select_records(args.data, args.val_split, None)
    front_for, interpolation = build_front(trained_front(loc_state), locator.image_size)
    enhance = front_for(records)
    val_set, located = classifier_dataset(args.data, args.val_split, locator, hand_net.image_size,
                                          hand_crop["side_over_box_height"], args.crop_a, args.cache,
                                          window_radius=radius, mirror_average=args.mirror_average,
                                          interpolation=interpolation, enhance=enhance, records=records)
    config = dict(hand_state["config"], features=locator.feature_size, fusion="late", aux_head=True)
    model = build_hand_classifier(**config).eval()
    model.trunk.load_state_dict(trunk)
    model.init_person_head(locator)

    # One pass with w = 1 gives both terms; each weight's logits are then person + w x hand.
    with torch.no_grad():
        model.hand_head.weight.copy_(head_weight)
        model.hand_head.bias.copy_(head_bias)
    full, hand, labels = val_logits(model, val_set)
    person = full - hand
    scores = {w: ((person + w * hand).argmax(1) == labels).float().mean().item() for w in args.weights}
    for w, accuracy in scores.items():
        print(f"  w = {w:<5} val accuracy {accuracy:.4f}", flush=True)
    best_w = min(scores, key=lambda w: (-scores[w], w))
    with torch.no_grad():
        model.hand_head.weight.mul_(best_w)
        model.hand_head.bias.mul_(best_w)
    logits, _, _ = val_logits(model, val_set)
    accuracy = (logits.argmax(1) == labels).float().mean().item()
    if abs(accuracy - scores[best_w]) > 1e-6:  # the folded weight must give what was scored
        raise SystemExit(f"fuse_hand: the fused net gives {accuracy:.4f} on val, the scored sum {scores[best_w]:.4f}")
    record = {"epoch": 0, "step": 0, "loss": F.cross_entropy(logits, labels).item(), "metric": accuracy}
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "best.pt")
    engine.save_checkpoint(
        path, model=model.state_dict(), task="hand_classifier", kind="hand_classifier", config=config,
        classes=list(GESTURES), hand_crop=hand_crop, epoch=0, step=0, val=record, best=record,
        args=dict(hand_state.get("args") or {}, crop_a=args.crop_a),
        locator=locator_record(locator, loc_state, args.locator),
        late_fusion={"hand_checkpoint": portable_path(args.hand), "hand_sha256": sha256_of(args.hand),
                     "hand_epoch": hand_state.get("epoch"),
                     "weight": best_w, "val_accuracy_by_weight": {str(w): s for w, s in scores.items()},
                     "chosen_on": args.val_split},
        data=dataset_description(args.data, (hand_state.get("data") or {}).get("train_records"), len(val_set)))
    guess = (person.argmax(1) == labels).float().mean().item()
    print(f"fused: w = {best_w}, val accuracy {accuracy:.4f} (locator guess alone {guess:.4f}) -> {path}")


if __name__ == "__main__":
    main()
