#!/usr/bin/python3
"""Average the weights of hand locators fine-tuned from one starting point into one locator (a
"model soup"; urgr_train/soup.py), and check it on the validation split.

  /usr/bin/python3 -m training.soup_locator --checkpoints models/single_locator/hand_locator.onnx \
      RUNS/finetune_a/locator/last.pt RUNS/finetune_b/locator/last.pt \
      --data DATASET --cache CACHE --mirror-average --out RUNS/soup

The ingredients must be fine-tunes of one model (e.g. of models/single_locator/hand_locator.onnx with
`train_hand.py --init-from`, on other records or seeds): the mean of nets trained apart from scratch
computes nothing useful, which the validation check shows. The soup runs at the cost of one locator,
unlike an ensemble. `--greedy` (Wortsman et al.'s greedy soup) adds the ingredients best first and keeps
each only if the soup's validation guess does not drop. Writes OUT/best.pt in train_hand.py's
checkpoint format (fuse_hand.py, evaluate.py and export_onnx.py read it as any locator); the
classifier's hand head is then re-weighted for it with fuse_hand.py. The test split is never read."""
import argparse
import os

from training.urgr_train import engine
from training.urgr_train.hand_dataset import HandLocatorDataset
from training.urgr_train.hand_models import build_hand_locator
from training.urgr_train.hand_stage import load_hand_checkpoint, locator_scores
from training.urgr_train.onnx_tools import sha256_of
from training.urgr_train.soup import average_state


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=engine.HelpFormatter)
    parser.add_argument("--checkpoints", nargs="+", required=True,
                        help="locators to average: train_hand.py --stage locator checkpoints or exported .onnx")
    parser.add_argument("--out", required=True, help="folder for best.pt")
    engine.add_locator_check_args(parser, "dataset folder whose val split checks the soup (required with --greedy)")
    parser.add_argument("--greedy", action="store_true",
                        help="add ingredients best first, each only if the val guess does not drop")
    args = parser.parse_args(argv)
    if args.greedy and not args.data:
        parser.error("--greedy needs --data (the val split decides)")
    if len(args.checkpoints) < 2:
        parser.error("--checkpoints: a soup needs at least two locators")
    return args


def load_ingredients(paths):
    """[(path, net, state)], refusing locators that differ in architecture or SR front."""
    ingredients = [(p, *load_hand_checkpoint(p, "hand_locator")) for p in paths]
    _, _, first = ingredients[0]
    for path, _, state in ingredients[1:]:
        if state["config"] != first["config"]:
            raise SystemExit(f"soup_locator: {path} is another architecture ({state['config']}) than "
                             f"{paths[0]} ({first['config']})")
        front, first_front = state.get("sr_front") or {"model": "none"}, first.get("sr_front") or {"model": "none"}
        if front.get("model") != first_front.get("model"):
            raise SystemExit(f"soup_locator: {path} was trained behind SR front {front.get('model')!r}, "
                             f"{paths[0]} behind {first_front.get('model')!r}")
    return ingredients


def soup_of(ingredients):
    """A fresh eval-mode locator holding the mean of the ingredients' folded weights."""
    nets = []
    for _, net, state in ingredients:
        copy = build_hand_locator(**state["config"])
        copy.load_state_dict(net.state_dict())
        nets.append(copy)
    net = build_hand_locator(**ingredients[0][2]["config"])
    net.load_state_dict(average_state(nets))
    return net.eval()


def validate(net, val_set, args):
    return {**locator_scores(net, val_set, args.hand_side, mirror_average=args.mirror_average),
            "mirror_average": args.mirror_average, "split": args.val_split}


def main(argv=None):
    args = parse_args(argv)
    engine.configure_cpu(args.threads)
    ingredients = load_ingredients(args.checkpoints)
    config = ingredients[0][2]["config"]
    val_set = None
    if args.data:
        probe = build_hand_locator(**config)
        val_set = HandLocatorDataset(args.data, args.val_split, probe.image_size, probe.grid, a=args.crop_a,
                                     cache_dir=args.cache)

    def report(name, result):
        print(f"  {name}: val guess {result['person_crop_accuracy']:.4f}, hand hit rate {result['metric']:.4f}",
              flush=True)

    scores = {}
    if val_set is not None:
        for path, net, _ in ingredients:
            scores[path] = validate(net, val_set, args)
            report(path, scores[path])
    chosen = list(ingredients)
    if args.greedy:
        ranked = sorted(ingredients, key=lambda i: scores[i[0]]["person_crop_accuracy"], reverse=True)
        chosen, best = [ranked[0]], scores[ranked[0][0]]
        for candidate in ranked[1:]:
            trial = validate(soup_of(chosen + [candidate]), val_set, args)
            keep = trial["person_crop_accuracy"] >= best["person_crop_accuracy"]
            report(f"+ {candidate[0]} ({'kept' if keep else 'left out'})", trial)
            if keep:
                chosen, best = chosen + [candidate], trial
    if len(chosen) == 1:  # greedy kept one ingredient: that locator itself, not a soup
        print(f"soup_locator: no ingredient improved on {chosen[0][0]} alone; writing it as the result")
    net = soup_of(chosen) if len(chosen) > 1 else chosen[0][1]
    val = validate(net, val_set, args) if val_set is not None else None
    if val is not None:
        report("soup", val)
    base = next((s for _, _, s in chosen if "args" in s), chosen[0][2])
    state = {k: v for k, v in base.items() if k not in ("optimiser", "imported_from", "best")}
    state.update(model=net.state_dict(), val=val,
                 soup={"ingredients": [{"checkpoint": os.path.abspath(p), "sha256": sha256_of(p),
                                        "val": scores.get(p)} for p, _, _ in chosen],
                       "left_out": [os.path.abspath(p) for p, _, _ in ingredients if all(p != c[0] for c in chosen)],
                       "rule": "greedy" if args.greedy else "uniform"})
    os.makedirs(args.out, exist_ok=True)
    out = os.path.join(args.out, "best.pt")
    engine.save_checkpoint(out, **state)
    print(f"soup of {len(chosen)} locators -> {out}")


if __name__ == "__main__":
    main()
