#!/usr/bin/python3
"""Train GViT (URGR paper, section 3.4) or a baseline classifier with cross-entropy on person crops.

Single process:   /usr/bin/python3 -m training.train_gvit --data DATASET --out runs/gvit
Several (DDP):    torchrun --nproc_per_node=N -m training.train_gvit --data DATASET --out runs/gvit [--device cuda]
Ablation:         --model gvit|vit|gcn|cnn|densenet   x   --sr-model none|bicubic|hqnet --hqnet-checkpoint runs/hqnet/best.pt
Told the pose:    --pose-maps (the shipped pose net's keypoints, cached by training.cache_pose, as 17 more
                  input channels: GViT's pixel graph gets them as node features; urgr_train/pose_maps.py)
best.pt keeps the highest validation accuracy.
"""
import argparse
import os

import torch.nn.functional as F

from training.urgr_train import GESTURES, engine
from training.urgr_train.dataset import GestureDataset
from training.urgr_train import pose_cache
from training.urgr_train.paths import portable_path
from training.urgr_train.models import CLASSIFIER_NAMES, DEFAULT_GVIT as D, build_classifier
from training.urgr_train.sr import DEFAULT_SR_MAX_DIAG, SR_MODES, SrMemo, dataset_description, enhance_batch, load_hqnet


# The paper's lr 0.00485 kept GViT at chance (16-17% validation accuracy for 4 epochs) on the synthetic
# set at batch 16; 0.001 learns (docs/EXPERIMENTS.md section 1).
GVIT_LR = 0.001


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=engine.HelpFormatter)
    engine.add_common_arguments(parser, default_epochs=30, default_lr=GVIT_LR)
    m = parser.add_argument_group("classifier (see training/MODEL_CHOICES.md)")
    m.add_argument("--model", choices=CLASSIFIER_NAMES, default="gvit")
    m.add_argument("--image-size", type=int, default=D["image_size"], help="square input size")
    m.add_argument("--gcn-channels", type=engine.int_list, default=D["gcn_channels"], help="GViT: channels of the two GC layers")
    m.add_argument("--gcn-self-loops", action="store_true",
                   help="GViT: each pixel is its own neighbour in the GC layers (E + I; the paper has no self "
                        "loops); docs/EXPERIMENTS.md section 1")
    m.add_argument("--patch", type=int, default=D["patch"], help="GViT/ViT: kernel = stride of the conv that makes the token grid")
    m.add_argument("--dim", type=int, default=D["dim"], help="GViT/ViT: transformer width")
    m.add_argument("--depth", type=int, default=D["depth"], help="GViT/ViT: transformer blocks")
    m.add_argument("--heads", type=int, default=D["heads"], help="GViT/ViT: attention heads")
    m.add_argument("--mlp-ratio", type=float, default=D["mlp_ratio"], help="GViT/ViT: MLP hidden width / dim")
    m.add_argument("--dropout", type=float, default=engine.PAPER_DROPOUT,
                   help="GViT: between the GC layers; GCN/CNN: between stages; DenseNet: drop_rate")
    m.add_argument("--vit-dropout", type=float, default=D["vit_dropout"], help="GViT/ViT: transformer dropout")
    m.add_argument("--pool", choices=["cls", "mean"], default=D["pool"], help="GViT/ViT: class token or token mean")
    m.add_argument("--gcn-stage-channels", type=engine.int_list, default=[16, 32, 64, 64], help="GCN baseline")
    m.add_argument("--cnn-channels", type=engine.int_list, default=[16, 32, 64, 64, 128], help="CNN baseline")
    m.add_argument("--growth-rate", type=int, default=12, help="DenseNet baseline")
    m.add_argument("--block-config", type=engine.int_list, default=[4, 8, 12, 8], help="DenseNet baseline")
    m.add_argument("--num-init-features", type=int, default=32, help="DenseNet baseline")
    m.add_argument("--label-smoothing", type=float, default=0.0, help="cross-entropy label smoothing")
    m.add_argument("--pose-maps", action="store_true",
                   help="the body pose's keypoints as more input channels (one map each, pose_maps.py), read from "
                        "the pose cache of --data (python3 -m training.cache_pose --data DATA)")
    m.add_argument("--pose-model", default=pose_cache.DEFAULT_MODEL, help="--pose-maps: the pose net whose cache is read")
    s = parser.add_argument_group("super-resolution in front of the classifier")
    s.add_argument("--sr-model", choices=SR_MODES, default="none",
                   help="none: the runtime resize; bicubic: bicubic resize of the crop; hqnet: HQ-Net on far users")
    s.add_argument("--hqnet-checkpoint", help="HQ-Net checkpoint (train_hqnet.py best.pt) for --sr-model hqnet")
    s.add_argument("--sr-max-diag", type=float, default=DEFAULT_SR_MAX_DIAG,
                   help="HQ-Net runs when the person box diagonal (frame pixels) is below this")
    s.add_argument("--sr-memo-draws", type=int, default=0, metavar="K",
                   help="run HQ-Net once per checkpoint on K epochs' augmentation draws and train on those "
                        "(epoch e reads draw e %% K; validation on one unaugmented pass) instead of on every "
                        "step; needs --cache, stored there (0: HQ-Net at every step)")
    args = parser.parse_args(argv)
    if args.sr_model == "hqnet" and not args.hqnet_checkpoint:
        parser.error("--sr-model hqnet needs --hqnet-checkpoint")
    if args.sr_memo_draws < 0:
        parser.error("--sr-memo-draws must be >= 0")
    if args.sr_memo_draws and (args.sr_model != "hqnet" or not args.cache):
        parser.error("--sr-memo-draws needs --sr-model hqnet and --cache")
    return args


def model_config(args):
    common = {"image_size": args.image_size, "dropout": args.dropout, "num_classes": len(GESTURES)}
    if args.model in ("gvit", "vit"):
        common.update(patch=args.patch, dim=args.dim, depth=args.depth, heads=args.heads,
                      mlp_ratio=args.mlp_ratio, vit_dropout=args.vit_dropout, pool=args.pool)
        if args.model == "gvit":
            if len(args.gcn_channels) != 2:
                raise SystemExit("--gcn-channels needs two numbers (the two GC layers)")
            common["gcn_channels"] = list(args.gcn_channels)
            if args.gcn_self_loops:
                common["gcn_self_loops"] = True
    elif args.model == "gcn":
        common["gcn_stage_channels"] = list(args.gcn_stage_channels)
    elif args.model == "cnn":
        common["cnn_channels"] = list(args.cnn_channels)
    else:
        common.update(growth_rate=args.growth_rate, block_config=list(args.block_config),
                      num_init_features=args.num_init_features)
    return common


class SrFront:
    """Applies the chosen SR to a batch on the device (HQ-Net on far users, requantised)."""

    def __init__(self, mode, checkpoint, max_diag, image_size, device):
        self.mode, self.max_diag, self.hqnet = mode, max_diag, None
        if mode == "hqnet":
            self.hqnet, state = load_hqnet(checkpoint, device)
            if state["config"]["image_size"] != image_size:
                raise SystemExit(f"HQ-Net {checkpoint} works at {state['config']['image_size']} px but the "
                                 f"classifier at {image_size}; train them at the same --image-size")

    def __call__(self, batch, device):
        images = batch["image"].to(device)
        if self.hqnet is None:
            return images
        return enhance_batch(images, batch["edges"].to(device), batch["diag"].to(device), self.hqnet,
                             self.max_diag)[0]


def main(argv=None):
    args = parse_args(argv)
    engine.configure_cpu(args.threads, args.release_memory)
    ctx = engine.Context(args.device)
    engine.seed_everything(args.seed + ctx.rank)
    interpolation = "cubic" if args.sr_model == "bicubic" else "runtime"
    pose = None
    if args.pose_maps:
        if args.sr_model == "hqnet":
            raise SystemExit("--pose-maps with --sr-model hqnet is not supported (HQ-Net restores 3 channels)")
        pose = pose_cache.load_required(args.data, args.pose_model)
    common = dict(size=args.image_size, a=args.crop_a, seed=args.seed, interpolation=interpolation,
                  with_edges=args.sr_model == "hqnet", cache_dir=args.cache, cache_workers=max(1, args.workers),
                  pose=pose)
    train_set = GestureDataset(args.data, args.train_split, augment=not args.no_augment, **common)
    val_set = GestureDataset(args.data, args.val_split, augment=False, **common)
    config = model_config(args)
    if pose is not None:
        config["in_channels"] = 3 + len(pose[1])
    model = build_classifier(args.model, **config)
    sr = SrFront(args.sr_model, args.hqnet_checkpoint, args.sr_max_diag, args.image_size, ctx.device)
    if args.sr_memo_draws:
        # Rank 0 builds the memos (one HQ-Net pass each), the other ranks then read them.
        if ctx.is_main:
            SrMemo(train_set, sr, args.hqnet_checkpoint, args.sr_memo_draws, device=ctx.device, workers=args.workers)
            SrMemo(val_set, sr, args.hqnet_checkpoint, 1, device=ctx.device, workers=args.workers)
        ctx.barrier()
        train_set = SrMemo(train_set, sr, args.hqnet_checkpoint, args.sr_memo_draws, log=None)
        val_set = SrMemo(val_set, sr, args.hqnet_checkpoint, 1, log=None)
        inputs = lambda batch, device: batch["image"].to(device)  # noqa: E731 - the SR is in the memo
    else:
        inputs = sr
    val_loader = engine.validation_loader(val_set, args.batch_size, args.workers)

    def step_loss(net, batch):
        logits = net(inputs(batch, ctx.device))
        return F.cross_entropy(logits, batch["label"].to(ctx.device), label_smoothing=args.label_smoothing)

    def validate(net):
        total, correct, loss = 0, 0, 0.0
        for batch in val_loader:
            labels = batch["label"].to(ctx.device)
            logits = net(inputs(batch, ctx.device))
            loss += F.cross_entropy(logits, labels, reduction="sum").item()
            correct += (logits.argmax(1) == labels).sum().item()
            total += labels.numel()
        return {"loss": loss / total, "metric": correct / total}

    meta = {"task": "classifier", "model_name": args.model, "config": config, "classes": list(GESTURES),
            "sr": {"mode": args.sr_model, "hqnet_checkpoint": args.hqnet_checkpoint, "max_diag": args.sr_max_diag,
                   "memo_draws": args.sr_memo_draws},
            "pose_maps": None if pose is None else {"keypoints": list(pose[1]), "model": portable_path(args.pose_model)},
            "data": dataset_description(args.data, len(train_set), len(val_set))}
    best = engine.fit(args, ctx, model, train_set, step_loss, validate, meta, higher_is_better=True)
    if ctx.is_main and best:
        print(f"best: epoch {best['epoch']} accuracy {best['metric']:.4f} -> {os.path.join(args.out, 'best.pt')}")
    ctx.close()


if __name__ == "__main__":
    main()
