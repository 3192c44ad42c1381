#!/usr/bin/python3
"""Join hand locators trained apart into one locator that reads them all (hand_models.LocatorEnsemble),
and check it on the validation split.

  /usr/bin/python3 -m training.ensemble_locators --locators models/single_locator/hand_locator.onnx RUNS/wide/locator/last.pt \\
      --heatmap-weights 1,0 --data DATASET --cache CACHE --mirror-average --out RUNS/ensemble

The ensemble's guess is the mean of the members' guesses (their logits: a geometric mean of their
probabilities), its features the members' features side by side, its heat map the members' heat maps
weighted by --heatmap-weights (1,0: the first member's alone, so the hand crops stay those a hand net
trained at that locator's centres saw). Unlike a weight soup (soup_locator.py) the members may be
trained from different starts and differ in width; it costs all the members' time. The runtime reads it
as any locator (one ONNX graph); a late-fused classifier is made for it with fuse_hand.py
(--locator OUT/best.pt), whose person head is then this ensemble's guess. Writes OUT/best.pt in
train_hand.py's checkpoint format. The test split is never read."""
import argparse
import os

from training.urgr_train import engine
from training.urgr_train.hand_dataset import HandLocatorDataset
from training.urgr_train.hand_models import build_hand_locator
from training.urgr_train.hand_stage import load_hand_checkpoint, locator_scores
from training.urgr_train.onnx_tools import sha256_of
from training.urgr_train.paths import portable_path


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=engine.HelpFormatter)
    parser.add_argument("--locators", nargs="+", required=True,
                        help="members: train_hand.py --stage locator checkpoints or exported .onnx (the first "
                             "one's input size and grid are the ensemble's)")
    parser.add_argument("--heatmap-weights", type=engine.float_list,
                        help="one weight >= 0 per member for the heat map (default: equal)")
    parser.add_argument("--out", required=True, help="folder for best.pt")
    engine.add_locator_check_args(parser, "dataset folder whose val split checks the ensemble and each member")
    args = parser.parse_args(argv)
    if len(args.locators) < 2:
        parser.error("--locators: an ensemble needs at least two locators")
    if args.heatmap_weights is not None and len(args.heatmap_weights) != len(args.locators):
        parser.error(f"--heatmap-weights: {len(args.heatmap_weights)} weights for {len(args.locators)} locators")
    return args


def load_members(paths):
    """[(path, net, state)], refusing members behind an SR front (the ensemble has one input) and
    ensembles as members."""
    members = []
    for path in paths:
        net, state = load_hand_checkpoint(path, "hand_locator")
        front = (state.get("sr_front") or {"model": "none"}).get("model", "none")
        if front != "none":
            raise SystemExit(f"ensemble_locators: {path} was trained behind SR front {front!r}; members must read "
                             "the plain person crop")
        if "members" in state["config"]:
            raise SystemExit(f"ensemble_locators: {path} is itself an ensemble; list its members instead")
        members.append((path, net, state))
    return members


def ensemble_of(members, heatmap_weights):
    """A fresh eval-mode LocatorEnsemble of the members' weights, its guess their mean guess."""
    config = {"members": [state["config"] for _, _, state in members],
              "heatmap_weights": list(heatmap_weights or [1.0 / len(members)] * len(members))}
    try:
        net = build_hand_locator(**config)
    except ValueError as err:
        raise SystemExit(f"ensemble_locators: {err}") from None
    for slot, (_, member, _) in zip(net.members, members):
        slot.load_state_dict(member.state_dict())
    net.set_mean_guess()
    return net.eval(), config


def main(argv=None):
    args = parse_args(argv)
    engine.configure_cpu(args.threads)
    members = load_members(args.locators)
    net, config = ensemble_of(members, args.heatmap_weights)
    scores, val = {}, None
    if args.data:
        val_set = HandLocatorDataset(args.data, args.val_split, net.image_size, net.grid, a=args.crop_a,
                                     cache_dir=args.cache)
        for name, candidate in [(p, m) for p, m, _ in members] + [("ensemble", net)]:
            result = {**locator_scores(candidate, val_set, args.hand_side, mirror_average=args.mirror_average),
                      "mirror_average": args.mirror_average, "split": args.val_split}
            scores[name] = result
            print(f"  {name}: val guess {result['person_crop_accuracy']:.4f}, hand hit rate {result['metric']:.4f}",
                  flush=True)
        val = scores.pop("ensemble")
    first = members[0][2]
    state = {"task": "hand_locator", "kind": "hand_locator", "config": config, "model": net.state_dict(),
             "classes": first.get("classes"), "epoch": None, "step": None, "val": val, "best": val,
             "data": first.get("data"), "sr_front": {"model": "none"},
             "args": dict(first.get("args") or {}, crop_a=args.crop_a),
             "ensemble": {"members": [{"checkpoint": portable_path(p), "sha256": sha256_of(p), "epoch": s.get("epoch"),
                                       "config": s["config"], "val": scores.get(p)} for p, _, s in members],
                          "heatmap_weights": config["heatmap_weights"], "guess": "mean of the members' logits"}}
    os.makedirs(args.out, exist_ok=True)
    out = os.path.join(args.out, "best.pt")
    engine.save_checkpoint(out, **state)
    print(f"ensemble of {len(members)} locators ({net.feature_size} features) -> {out}")


if __name__ == "__main__":
    main()
