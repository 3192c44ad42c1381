#!/usr/bin/python3
"""Session 14: the person detector's backbone (models/person_detector.onnx, NanoDet trained on COCO)
fine-tuned end to end with the gesture head of pretrained_head.py, on the person crop.

The crop, its augmentation and the hand heat-map target are HandLocatorDataset's (the runtime's crop
rule at --size px; the heat map on the head's --size/16 grid). The net renormalises urgr's tensors
((x/255 - 0.5)/0.5, BGR) to the detector's own (BGR, mean 103.53/116.28/123.675, std 57.375/57.12/
58.395: its sidecar) as its first step. Validation reads each crop and its mirror image and
averages the logits (the locator's mirror read). Checkpoints last.pt / best.pt every epoch;
--resume continues from last.pt.

  /usr/bin/python3 training/experiments/2026-12-pretrained/finetune.py --data /work/data/synth \
      --cache /work/data/cache --out /work/runs/ft128 --init-head /work/runs/pre128/head_a/last.pt
"""
import argparse
import json
import math
import os
import sys
import time

import numpy as np
import torch
from torch import nn

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(HERE, "..", "2026-12-hands"))
from diag_common import BIN_HEADER, per_bin  # noqa: E402
from evaluate import accuracy_of, confusion  # noqa: E402  (training/evaluate.py)
from extract_features import REPO, TENSORS  # noqa: E402
from pretrained_head import Head  # noqa: E402
from urgr_train import GESTURES, preprocess  # noqa: E402
from urgr_train.dataset import DISTANCE_BINS, distance_bin  # noqa: E402
from urgr_train.hand_dataset import HandLocatorDataset  # noqa: E402
from urgr_train.onnx_backbone import OnnxTrunk  # noqa: E402


class PretrainedGestureNet(nn.Module):
    """urgr tensor -> detector normalisation -> frozen-layout trunk -> head: (logits, heat logits)."""

    def __init__(self, detector_onnx, detector_sidecar, levels, width, dropout, urgr_input=True):
        super().__init__()
        side = json.load(open(detector_sidecar))["input"]
        if side["color_order"] != preprocess.COLOR_ORDER:
            raise ValueError("detector and urgr tensors disagree on colour order")
        mean = torch.tensor(side["mean"]).view(1, 3, 1, 1)
        std = torch.tensor(side["std"]).view(1, 3, 1, 1)
        # x_urgr = (p * SCALE - MEAN) / STD  ->  p = (x_urgr * STD + MEAN) / SCALE  ->  (p - mean) / std
        gain = torch.full((1, 3, 1, 1), preprocess.STD / preprocess.SCALE) / std
        offset = (preprocess.MEAN / preprocess.SCALE - mean) / std
        if not urgr_input:
            gain, offset = torch.ones_like(gain), torch.zeros_like(offset)
        self.register_buffer("gain", gain)
        self.register_buffer("offset", offset)
        self.levels = levels
        self.trunk = OnnxTrunk(detector_onnx, [TENSORS[lv] for lv in levels])
        with torch.no_grad():  # each level's channel count, read off the trunk itself
            probe = self.trunk(torch.zeros(1, 3, 32, 32))
        self.head = Head({lv: f.shape[1] for lv, f in zip(levels, probe)}, width, dropout)

    def forward(self, x):
        feats = self.trunk(x * self.gain + self.offset)
        return self.head(dict(zip(self.levels, feats)))


class _Affine(nn.Module):
    """An eval-mode BatchNorm2d as an explicit per-channel multiply-add. OpenCV 4.6 miscomputes a
    BatchNormalization node that follows a graph input or an Add (seen here: errors of 2-5 on the
    head's input projections and on its trunk's first BN); a Mul + Add of constants it runs right."""

    def __init__(self, bn):
        super().__init__()
        scale = bn.weight / torch.sqrt(bn.running_var + bn.eps)
        self.register_buffer("scale", scale.detach().view(1, -1, 1, 1).clone())
        self.register_buffer("shift", (bn.bias - bn.running_mean * scale).detach().view(1, -1, 1, 1).clone())

    def forward(self, x):
        return x * self.scale + self.shift


class _LogitsOnly(nn.Module):
    def __init__(self, net):
        super().__init__()
        self.net = net

    def forward(self, x):
        return self.net(x)[0]


def export_form(model):
    """A copy of the eval-mode net as the graph runs it: BatchNorms as constant multiply-adds
    (_Affine), logits only, no gradients."""
    import copy
    net = copy.deepcopy(model).eval()
    for module in list(net.modules()):
        for name, child in list(module.named_children()):
            if isinstance(child, nn.BatchNorm2d):
                setattr(module, name, _Affine(child))
    for q in net.parameters():
        q.requires_grad_(False)
    return _LogitsOnly(net).eval()


def export_for_runtime(args):
    """--export: the checkpoint as a urgr classifier in --out-dir (<name>.onnx + sidecar, read by
    urgr::GestureClassifier with the mirror read it was validated under) and its parity fixture in
    --fixture-dir, through urgr_train.export (OpenCV against PyTorch on a random input and the parity
    crop; export_staged: a failed check replaces nothing)."""
    import datetime

    import cv2
    from urgr_train.export import OPSET, build_sidecar, export_staged, write_sidecar
    from urgr_train.onnx_tools import sha256_of
    model, checkpoint = net_from_checkpoint(args.export)
    trained = checkpoint["args"]
    graph = export_form(model)
    size = trained["size"]
    onnx_path, report = export_staged(graph, "classifier", args.name, args.out_dir, size, args.fixture_dir,
                                      "finetune.py --export")
    detector = os.path.join(REPO, "models", "person_detector.onnx")
    config = {"image_size": size, "levels": trained["levels"], "width": trained["width"],
              "dropout": trained["dropout"], "backbone": "models/person_detector.onnx (NanoDet, COCO; its PROVENANCE.md) up to "
              + ", ".join(TENSORS[lv] for lv in trained["levels"].split(",")), "backbone_sha256": sha256_of(detector)}
    log = checkpoint["log"]
    metrics = {"validation": log[-1], "best_validation_mirror_read": checkpoint["best"]}
    if args.metrics:
        metrics["evaluation"] = json.load(open(args.metrics))
    training = {"description": args.description, "task": "classifier",
                "script": "training/experiments/2026-12-pretrained/finetune.py", "checkpoint": os.path.abspath(args.export),
                "epoch": checkpoint["epoch"], "steps": checkpoint["step"], "data": os.path.abspath(trained["data"]),
                "hyperparameters": {k: trained[k] for k in ("epochs", "lr", "trunk_lr", "weight_decay", "warmup_steps",
                                                            "heat_weight", "batch", "seed", "init_head") if k in trained}}
    provenance = {"exported_by": "training/experiments/2026-12-pretrained/finetune.py --export",
                  "exported_at": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
                  "torch": torch.__version__, "opset": OPSET, "opencv_checked": cv2.__version__,
                  "opencv_max_abs_diff": report["opencv_max_abs_diff"], "graph_fixes": report["graph_fixes"],
                  "batchnorm": "written as constant multiply-adds (OpenCV 4.6 miscomputes BatchNormalization after "
                               "a graph input or an Add)"}
    sidecar = build_sidecar(args.name, f"{args.name}.onnx", onnx_path, "classifier", size, config, training=training,
                            metrics=metrics, provenance=provenance, mirror_average=True)
    write_sidecar(os.path.join(args.out_dir, f"{args.name}.json"), sidecar)
    print(f"wrote {onnx_path} ({os.path.getsize(onnx_path) / 1e6:.1f} MB) and its sidecar; OpenCV vs PyTorch "
          f"{report['opencv_max_abs_diff']:.2g}" + (f"; parity fixture {report['fixture']}" if report["fixture"] else ""))


def build_net(levels, width, dropout):
    return PretrainedGestureNet(os.path.join(REPO, "models", "person_detector.onnx"),
                                os.path.join(REPO, "models", "person_detector.json"), levels.split(","), width, dropout)


def net_from_checkpoint(path):
    """(net with the checkpoint's weights, the checkpoint): the net as it was trained (its training
    args are checkpoint["args"])."""
    checkpoint = torch.load(path)
    trained = checkpoint["args"]
    net = build_net(trained["levels"], trained["width"], trained["dropout"])
    net.load_state_dict(checkpoint["model"])
    return net, checkpoint


def evaluate(model, loader):
    model.eval()
    logits, labels, dist = [], [], []
    with torch.no_grad():
        for b in loader:
            x = b["image"]
            plain, _ = model(x)
            mirror, _ = model(torch.flip(x, [3]))
            logits.append(torch.stack([plain, mirror]))
            labels.append(b["label"])
            dist.append(b["distance"])
    logits, labels, dist = torch.cat(logits, 1), torch.cat(labels), torch.cat(dist)
    acc = {k: float((v.argmax(1) == labels).float().mean()) for k, v in
           (("plain", logits[0]), ("mirror_read", logits[0] + logits[1]))}
    return acc, logits, labels, dist


def evaluate_checkpoint(args):
    """Accuracy overall, per distance bin and the confusion matrix of the mirror read on a split."""
    model, checkpoint = net_from_checkpoint(args.evaluate)
    trained = checkpoint["args"]
    data = HandLocatorDataset(args.val_data or args.data, args.eval_split, trained["size"], trained["size"] // 16,
                              augment=False, cache_dir=args.cache)
    loader = torch.utils.data.DataLoader(data, batch_size=64, num_workers=args.workers)
    acc, logits, labels, dist = evaluate(model, loader)
    pairs = list(zip(labels.tolist(), (logits[0] + logits[1]).argmax(1).tolist()))
    bins = {}
    for low, high in DISTANCE_BINS:
        inside = [pair for pair, d in zip(pairs, dist.tolist()) if distance_bin(d) == f"{low}-{high}"]
        bins[f"{low}-{high}"] = {"samples": len(inside), "accuracy": accuracy_of(inside)}
    result = {"checkpoint": args.evaluate, "split": args.eval_split, "samples": len(labels), **acc,
              "per_bin": bins, "classes": list(GESTURES), "confusion": confusion(pairs)}
    print(json.dumps(result, indent=1))
    if args.out_json:
        json.dump(result, open(args.out_json, "w"), indent=1)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", help="dataset folder (training and --evaluate)")
    p.add_argument("--cache", help="crop cache folder (training and --evaluate)")
    p.add_argument("--out", help="run folder (training)")
    p.add_argument("--val-data", default=None, help="dataset folder of the val split (default --data)")
    p.add_argument("--size", type=int, default=128)
    p.add_argument("--levels", default="s16,s32,fpn8")
    p.add_argument("--width", type=int, default=192)
    p.add_argument("--dropout", type=float, default=0.3)
    p.add_argument("--init-head", default=None, help="pretrained_head.py checkpoint to start the head from")
    p.add_argument("--epochs", type=int, default=8)
    p.add_argument("--lr", type=float, default=0.001, help="peak lr of the head")
    p.add_argument("--trunk-lr", type=float, default=0.0003, help="peak lr of the pretrained trunk")
    p.add_argument("--weight-decay", type=float, default=0.01)
    p.add_argument("--warmup-steps", type=int, default=100)
    p.add_argument("--heat-weight", type=float, default=1.0)
    p.add_argument("--batch", type=int, default=32)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--resume", action="store_true")
    p.add_argument("--evaluate", default=None, metavar="CHECKPOINT",
                   help="no training: read --eval-split of --val-data/--data with this checkpoint")
    p.add_argument("--eval-split", default="test")
    p.add_argument("--out-json", default=None, help="--evaluate: write the numbers here")
    p.add_argument("--export", default=None, metavar="CHECKPOINT",
                   help="no training: write this checkpoint as a urgr classifier (ONNX + sidecar, mirror read) "
                        "to --out-dir and its parity fixture to --fixture-dir")
    p.add_argument("--name", default="nanodet_gesture", help="--export: model name and file stem")
    p.add_argument("--out-dir", default=os.path.join(REPO, "models"), help="--export: where <name>.onnx/.json go")
    p.add_argument("--fixture-dir", default=os.path.join(REPO, "test", "fixtures", "nets"),
                   help="--export: where the parity fixture goes ('' for none)")
    p.add_argument("--metrics", default=None, help="--export: an --evaluate --out-json to copy into the sidecar")
    p.add_argument("--description", default="", help="--export: free text for the sidecar's training block")
    args = p.parse_args()
    needed = [] if args.export else ["data", "cache"] if args.evaluate else ["data", "cache", "out"]
    missing = [f"--{k}" for k in needed if getattr(args, k) is None]
    if missing:
        p.error("needs " + ", ".join(missing))
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    if args.evaluate:  # the net as the checkpoint was trained, whatever --size / --levels / --width say
        return evaluate_checkpoint(args)
    if args.export:
        return export_for_runtime(args)
    grid = args.size // 16
    model = build_net(args.levels, args.width, args.dropout)
    if args.init_head:
        model.head.load_state_dict(torch.load(args.init_head)["model"])
    train = HandLocatorDataset(args.data, "train", args.size, grid, augment=True, seed=args.seed, cache_dir=args.cache)
    val = HandLocatorDataset(args.val_data or args.data, "val", args.size, grid, augment=False, cache_dir=args.cache)
    train_loader = torch.utils.data.DataLoader(train, batch_size=args.batch, shuffle=True, drop_last=True,
                                               num_workers=args.workers, persistent_workers=args.workers > 0)
    val_loader = torch.utils.data.DataLoader(val, batch_size=64, num_workers=args.workers)
    opt = torch.optim.AdamW([{"params": model.trunk.parameters(), "lr": args.trunk_lr},
                             {"params": model.head.parameters(), "lr": args.lr}], weight_decay=args.weight_decay)
    peaks = [args.trunk_lr, args.lr]
    total = args.epochs * len(train_loader)
    os.makedirs(args.out, exist_ok=True)
    start_epoch, step, best, log = 0, 0, -1.0, []
    last_path = os.path.join(args.out, "last.pt")
    if args.resume and os.path.exists(last_path):
        ck = torch.load(last_path)
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        start_epoch, step, best, log = ck["epoch"], ck["step"], ck["best"], ck["log"]
        print(f"resumed after epoch {start_epoch}", flush=True)
    t0 = time.time()
    for epoch in range(start_epoch, args.epochs):
        train.set_epoch(epoch)
        model.train()
        running = 0.0
        for i, b in enumerate(train_loader):
            f = min(1.0, (step + 1) / args.warmup_steps) if step < args.warmup_steps else \
                0.5 * (1 + math.cos(math.pi * (step - args.warmup_steps) / max(1, total - args.warmup_steps)))
            for g, peak in zip(opt.param_groups, peaks):
                g["lr"] = peak * f
            logits, heat = model(b["image"])
            loss = nn.functional.cross_entropy(logits, b["label"])
            has = b["has_hand"]
            if args.heat_weight > 0 and has.any():
                loss = loss + args.heat_weight * -(b["heat"][has] * heat[has].log_softmax(1)).sum(1).mean()
            opt.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(model.parameters(), 1.0)
            opt.step()
            step += 1
            running += float(loss)
            if i % 100 == 0:
                print(f"epoch {epoch + 1} step {i}/{len(train_loader)} loss {running / (i + 1):.3f} "
                      f"{time.time() - t0:.0f} s", flush=True)
        acc, logits, labels, dist = evaluate(model, val_loader)
        log.append({"epoch": epoch + 1, "train_loss": running / len(train_loader), **acc,
                    "seconds": round(time.time() - t0)})
        print(json.dumps(log[-1]), flush=True)
        payload = {"model": model.state_dict(), "optimizer": opt.state_dict(), "epoch": epoch + 1, "step": step,
                   "best": max(best, acc["mirror_read"]), "log": log, "args": vars(args)}
        torch.save(payload, last_path + ".tmp")
        os.replace(last_path + ".tmp", last_path)
        if acc["mirror_read"] > best:
            best = acc["mirror_read"]
            torch.save(payload, os.path.join(args.out, "best.pt"))
            np.save(os.path.join(args.out, "best_val_logits.npy"), logits.numpy())
        print("mirror read per bin (" + BIN_HEADER + "):",
              per_bin(((logits[0] + logits[1]).argmax(1) == labels).tolist(), dist.tolist()), flush=True)
    json.dump(log, open(os.path.join(args.out, "log.json"), "w"), indent=1)


if __name__ == "__main__":
    main()
