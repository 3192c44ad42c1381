#!/usr/bin/python3
"""Session 14: do the fine-tuned pretrained net (finetune.py) and the shipped locator's person-crop
guess (trained from scratch) err on different samples? Each under the mirror read, and the mean of
their softmax probabilities, overall and per distance bin, with the paired count against the
locator alone. (The shipped classifier's hand term, +0.35 points on val, is left out, as in
ensemble_diag.py.) With --pair-probabilities (training/evaluate.py --out-probabilities of the shipped
hand stage on the same split), also the hand stage itself and its mean with the pretrained net, against
the hand stage alone (session 15).

  /usr/bin/python3 training/experiments/2026-12-pretrained/ensemble_pretrained.py /work/data/synth \
      /work/data/cache models/hand_locator.onnx /work/runs/ft128/best.pt --split val
"""
import argparse
import os
import sys

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(HERE, "..", "2026-12-hands"))
from diag_common import BIN_HEADER, paired, per_bin  # noqa: E402
from finetune import evaluate, net_from_checkpoint  # noqa: E402
from urgr_train import GESTURES  # noqa: E402
from urgr_train.hand_dataset import HandLocatorDataset  # noqa: E402
from urgr_train.hand_stage import load_hand_checkpoint, locate  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("data")
    p.add_argument("cache")
    p.add_argument("locator")
    p.add_argument("pretrained")
    p.add_argument("--split", default="val")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--pair-probabilities", metavar="NPY",
                   help="evaluate.py --out-probabilities of the hand stage on this split (record order)")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    with torch.no_grad():
        locator, _ = load_hand_checkpoint(args.locator, "hand_locator")
        data = HandLocatorDataset(args.data, args.split, locator.image_size, locator.grid, cache_dir=args.cache)
        p_locator = torch.softmax(locate(locator.eval(), data, mirror_average=True)[3], 1)
        net, checkpoint = net_from_checkpoint(args.pretrained)
        trained = checkpoint["args"]
        pdata = HandLocatorDataset(args.data, args.split, trained["size"], trained["size"] // 16, cache_dir=args.cache)
        _, logits, _, _ = evaluate(net, torch.utils.data.DataLoader(pdata, batch_size=64))
        p_pre = torch.softmax((logits[0] + logits[1]) / 2, 1)
    labels = torch.tensor([GESTURES.index(r["gesture"]) for r in data.records])
    distances = [r["distance_m"] for r in data.records]
    print(f"{args.split}: {len(labels)} samples; accuracy overall, then per bin {BIN_HEADER}")

    def report(readers, base_name):
        """One line per (name, probabilities), against the first reader's right answers."""
        base = (readers[0][1].argmax(1) == labels).tolist()
        for name, prob in readers:
            correct = (prob.argmax(1) == labels).tolist()
            print(f"  {name}: {100 * sum(correct) / len(correct):.2f}%  ({per_bin(correct, distances)}); "
                  f"against {base_name}: {paired(correct, base)}")

    report([(args.locator, p_locator), (args.pretrained, p_pre), ("mean of the two", (p_locator + p_pre) / 2)],
           "the locator")
    if args.pair_probabilities:
        p_pair = torch.from_numpy(np.load(args.pair_probabilities))
        if p_pair.shape != p_pre.shape:
            raise SystemExit(f"{args.pair_probabilities}: {tuple(p_pair.shape)} probabilities, the split has "
                             f"{tuple(p_pre.shape)}: another split or dataset folder?")
        report([("hand stage", p_pair), ("mean of the hand stage and the pretrained net", (p_pair + p_pre) / 2)],
               "the hand stage")


if __name__ == "__main__":
    main()
