#!/usr/bin/python3
"""Refit the two linear heads of a late-fusion hand classifier on records neither net was trained on.

The shipped hand classifier (fuse_hand.py, fusion "late") is linear in what the two nets give it:

    logits = person_head(locator features) + hand_head(pooled hand-crop trunk)

person_head is the locators' own gesture head (for the ensemble: the mean of its members' heads,
each trained on its own training records) and hand_head is the hand-only net's head times the
fusion weight chosen on val. Both were fitted to records the nets had been trained on, where their
features are more certain than on new ones. This script keeps both nets as they are (so the pair's
locator probe and every feature stay the same) and fits the 6 x (F + C) weights and the bias anew
on a split of fresh records (--fit-split: the train split's backgrounds under another seed, never
read by either net's training), by cross-entropy with an L2 pull toward the shipped weights
(--l2, chosen on --val-split; the test split is never read here):

    loss = CE(Z W^T + b) + l2 x (|W - W0|^2 + |b - b0|^2),     Z = [locator features, pooled hand trunk]

Each record is read as the runtime reads it: the classifier's own hand crop rule at the locator's
centres (mirror read as the classifier's hand_crop block says).

  /usr/bin/python3 -m training.refit_fusion --locator models/hand_locator.onnx \
      --classifier models/hand_classifier.onnx --data DATA --fit-split train --cache CACHE --out RUNS/refit
  /usr/bin/python3 -m training.export_onnx --checkpoint RUNS/refit/best.pt --out-dir DIR

Writes OUT/best.pt in train_hand.py's classifier checkpoint format (export_onnx.py and evaluate.py
read it) and OUT/refit.json (accuracy and loss on val for every l2)."""
import argparse
import json
import os

import torch
import torch.nn.functional as F

from training.urgr_train import GESTURES, engine
from training.urgr_train.hand_dataset import HandLocatorDataset, mirror_average_of, window_radius_of
from training.urgr_train.hand_stage import check_locator_pair, classifier_dataset, load_hand_checkpoint
from training.urgr_train.onnx_tools import sha256_of
from training.urgr_train.sr import build_front, dataset_description, trained_front


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=engine.HelpFormatter)
    parser.add_argument("--locator", required=True, help="hand locator (.onnx with sidecar, or checkpoint)")
    parser.add_argument("--classifier", required=True, help="its late-fusion hand classifier (.onnx or checkpoint)")
    parser.add_argument("--data", required=True, help="dataset folder holding --fit-split and --val-split")
    parser.add_argument("--fit-split", default="train",
                        help="records to fit on: fresh ones, not those either net was trained on")
    parser.add_argument("--val-split", default="val", help="chooses --l2")
    parser.add_argument("--cache", help="crop cache folder (as train_hand.py)")
    parser.add_argument("--crop-a", type=float, default=6.5, help="the person crop rule's a")
    parser.add_argument("--l2", type=engine.float_list, default=[1e-1, 1e-2, 1e-3, 1e-4],
                        help="pulls toward the shipped weights tried on val (the best kept; of equals the strongest)")
    parser.add_argument("--iterations", type=int, default=300, help="L-BFGS iterations per l2")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--out", required=True, help="folder for best.pt and refit.json")
    return parser.parse_args(argv)


@torch.no_grad()
def inputs_of(classifier, dataset):
    """(Z [N, F + C], labels [N]): the locator features and the pooled hand trunk of every record."""
    rows, labels = [], []
    for batch in engine.validation_loader(dataset, 64, 0):
        pooled = classifier.pool(classifier.trunk(batch["hand"]))
        rows.append(torch.cat([batch["features"], pooled], 1))
        labels.append(batch["label"])
    return torch.cat(rows).double(), torch.cat(labels)


def heads_as_one(classifier):
    """(W [6, F + C], b [6]) of person_head and hand_head side by side (their biases summed)."""
    weight = torch.cat([classifier.person_head.weight, classifier.hand_head.weight], 1).detach().double()
    bias = (classifier.person_head.bias + classifier.hand_head.bias).detach().double()
    return weight, bias


def fit(z, labels, weight0, bias0, l2, iterations):
    """Minimises mean CE + l2 (|W - W0|^2 + |b - b0|^2) from (W0, b0) by L-BFGS; returns (W, b)."""
    weight = weight0.clone().requires_grad_(True)
    bias = bias0.clone().requires_grad_(True)
    optimizer = torch.optim.LBFGS([weight, bias], lr=1.0, max_iter=iterations, history_size=20,
                                  line_search_fn="strong_wolfe", tolerance_grad=1e-9, tolerance_change=1e-12)

    def closure():
        optimizer.zero_grad()
        pull = ((weight - weight0) ** 2).sum() + ((bias - bias0) ** 2).sum()
        loss = F.cross_entropy(z @ weight.T + bias, labels) + l2 * pull
        loss.backward()
        return loss

    optimizer.step(closure)
    return weight.detach(), bias.detach()


def scored(z, labels, weight, bias):
    logits = z @ weight.T + bias
    return (logits.argmax(1) == labels).double().mean().item(), F.cross_entropy(logits, labels).item()


def main(argv=None):
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    locator, loc_state = load_hand_checkpoint(args.locator, "hand_locator")
    classifier, state = load_hand_checkpoint(args.classifier, "hand_classifier")
    if state["config"].get("fusion") != "late":
        raise SystemExit(f"refit_fusion: {args.classifier} is not a late-fusion classifier "
                         f"(fusion {state['config'].get('fusion')!r}); nothing linear to refit")
    if not check_locator_pair(locator, state, args.locator, args.classifier):
        print(f"refit_fusion: {args.classifier} records no locator probe; the pair is not checked", flush=True)
    hand_crop = state["hand_crop"]
    front_for, interpolation = build_front(trained_front(loc_state), locator.image_size)

    def split_inputs(split):
        records = HandLocatorDataset.select_records(args.data, split, None)
        dataset, _ = classifier_dataset(args.data, split, locator, classifier.image_size,
                                        hand_crop["side_over_box_height"], args.crop_a, args.cache,
                                        window_radius=window_radius_of(hand_crop),
                                        mirror_average=mirror_average_of(hand_crop), interpolation=interpolation,
                                        enhance=front_for(records), records=records)
        z, labels = inputs_of(classifier, dataset)
        print(f"refit_fusion: {split}: {len(labels)} records read", flush=True)
        return z, labels, dataset

    z_fit, y_fit, fit_set = split_inputs(args.fit_split)
    z_val, y_val, val_set = split_inputs(args.val_split)
    n_fit, n_val = len(fit_set), len(val_set)
    weight0, bias0 = heads_as_one(classifier)
    shipped = dict(zip(("val_accuracy", "val_loss"), scored(z_val, y_val, weight0, bias0)))
    shipped["fit_accuracy"] = scored(z_fit, y_fit, weight0, bias0)[0]
    print(f"  as given: val accuracy {shipped['val_accuracy']:.4f}, loss {shipped['val_loss']:.4f} "
          f"(fit split {shipped['fit_accuracy']:.4f})", flush=True)
    results, fitted = {}, {}
    for l2 in args.l2:
        weight, bias = fit(z_fit, y_fit, weight0, bias0, l2, args.iterations)
        accuracy, loss = scored(z_val, y_val, weight, bias)
        results[str(l2)] = {"val_accuracy": accuracy, "val_loss": loss,
                            "fit_accuracy": scored(z_fit, y_fit, weight, bias)[0],
                            "moved": (weight - weight0).norm().item() / weight0.norm().item()}
        fitted[l2] = (weight, bias)
        print(f"  l2 = {l2:<8g} val accuracy {accuracy:.4f}, loss {loss:.4f} (fit split "
              f"{results[str(l2)]['fit_accuracy']:.4f}; weights moved {results[str(l2)]['moved']:.3f} of their norm)",
              flush=True)
    best = min(args.l2, key=lambda l2: (-results[str(l2)]["val_accuracy"], -l2))
    weight, bias = fitted[best]
    features = classifier.person_head.weight.shape[1]
    with torch.no_grad():
        classifier.person_head.weight.copy_(weight[:, :features].float())
        classifier.hand_head.weight.copy_(weight[:, features:].float())
        classifier.person_head.bias.copy_(bias.float())
        classifier.hand_head.bias.zero_()
    accuracy, loss = forward_scored(classifier, val_set)
    if abs(accuracy - results[str(best)]["val_accuracy"]) > 1e-3:  # the written net must give what was scored
        raise SystemExit(f"refit_fusion: the written heads give {accuracy:.4f} on val, the fit {results[str(best)]['val_accuracy']:.4f}")
    record = {"epoch": 0, "step": 0, "loss": loss, "metric": accuracy}
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "best.pt")
    refit = {"classifier": os.path.abspath(args.classifier), "classifier_sha256": sha256_of(args.classifier),
             "fit_split": args.fit_split, "fit_records": n_fit, "val_split": args.val_split, "val_records": n_val,
             "l2": best, "by_l2": results, "as_given": shipped}
    engine.save_checkpoint(
        path, model=classifier.state_dict(), task="hand_classifier", kind="hand_classifier", config=state["config"],
        classes=list(GESTURES), hand_crop=hand_crop, epoch=0, step=0, val=record, best=record,
        args={"crop_a": args.crop_a}, locator=state.get("locator"), late_fusion=state.get("late_fusion"),
        refit=refit, data=dataset_description(args.data, n_fit, n_val))
    with open(os.path.join(args.out, "refit.json"), "w") as f:
        json.dump(refit, f, indent=1)
    print(f"refit: l2 = {best}, val accuracy {accuracy:.4f} (as given {shipped['val_accuracy']:.4f}) -> {path}")


@torch.no_grad()
def forward_scored(classifier, dataset):
    """(accuracy, mean CE) of the classifier run whole (trunk, pool, both heads) on a dataset: what
    export_onnx.py will export, in float32 (the fit ran in float64, hence the check's tolerance)."""
    logits, labels = [], []
    for batch in engine.validation_loader(dataset, 64, 0):
        logits.append(classifier(batch["hand"], batch["features"]))
        labels.append(batch["label"])
    logits, labels = torch.cat(logits), torch.cat(labels)
    return (logits.argmax(1) == labels).float().mean().item(), F.cross_entropy(logits, labels).item()


if __name__ == "__main__":
    main()
