#!/usr/bin/python3
"""Train HQ-Net (URGR paper, section 3.3) with pixel MSE on (degraded crop, clean crop) pairs.

Single process:   /usr/bin/python3 -m training.train_hqnet --data DATASET --out runs/hqnet
Several (DDP):    torchrun --nproc_per_node=N -m training.train_hqnet --data DATASET --out runs/hqnet [--device cuda]
Pairs: the crop of `hr_image` where a record has one, else the paper's degradation of crops at
--degrade-distance metres. Validation each epoch reports PSNR of HQ-Net and of the unrestored input
(the bicubic / no-SR baseline); best.pt keeps the highest HQ-Net PSNR.
"""
import argparse
import os

import torch.nn.functional as F

from training.urgr_train import engine
from training.urgr_train.dataset import HQPairDataset, psnr_from_mse
from training.urgr_train.models import DEFAULT_HQNET as D, build_hqnet
from training.urgr_train.sr import dataset_description

# The normalised range [-1, 1] spans 255 pixel values: MSE in pixels = MSE * 127.5^2.
PIXELS_PER_UNIT = 127.5


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=engine.HelpFormatter)
    engine.add_common_arguments(parser, default_epochs=30)
    m = parser.add_argument_group("HQ-Net architecture (see training/MODEL_CHOICES.md)")
    m.add_argument("--image-size", type=int, default=D["image_size"], help="square input/output size (multiple of 8)")
    m.add_argument("--width", type=int, default=D["width"], help="base channel width of the image paths and decoder")
    m.add_argument("--edge-width", type=int, default=D["edge_width"], help="channel width of the Canny-edge path")
    m.add_argument("--latent", type=engine.int_list, default=D["latent"],
                   help="latent channels edge,attention,auto-encoder (paper: 284,552,2048)")
    m.add_argument("--attn-heads", type=int, default=D["attn_heads"], help="heads of the attention path")
    m.add_argument("--dropout", type=float, default=engine.PAPER_DROPOUT, help="Dropout2d on the joined latent")
    d = parser.add_argument_group("pairs")
    d.add_argument("--jpeg-min", type=int, default=10, help="lowest JPEG quality of the degradation")
    d.add_argument("--jpeg-max", type=int, default=40, help="highest JPEG quality of the degradation")
    d.add_argument("--degrade-distance", type=float, nargs=2, default=[2.0, 8.0], metavar=("MIN", "MAX"),
                   help="distances (m) whose crops are sharp enough to be degradation targets")
    args = parser.parse_args(argv)
    if len(args.latent) != 3:
        parser.error("--latent needs three numbers: edge,attention,auto-encoder")
    if not 1 <= args.jpeg_min <= args.jpeg_max <= 100:
        parser.error("--jpeg-min/--jpeg-max must satisfy 1 <= min <= max <= 100")
    return args


def model_config(args):
    return {"image_size": args.image_size, "width": args.width, "edge_width": args.edge_width,
            "latent": list(args.latent), "attn_heads": args.attn_heads, "dropout": args.dropout}


def make_datasets(args):
    common = dict(size=args.image_size, a=args.crop_a, seed=args.seed,
                  jpeg_quality=(args.jpeg_min, args.jpeg_max), degrade_distance=tuple(args.degrade_distance),
                  cache_dir=args.cache, cache_workers=max(1, args.workers))
    train = HQPairDataset(args.data, args.train_split, augment=not args.no_augment, **common)
    val = HQPairDataset(args.data, args.val_split, augment=False, **common)
    return train, val


def evaluate_pairs(model, loader, device):
    """Mean MSE (normalised units) of HQ-Net and of the unrestored input against the targets."""
    total, model_se, input_se = 0, 0.0, 0.0
    for batch in loader:
        x, e, y = batch["input"].to(device), batch["edges"].to(device), batch["target"].to(device)
        out = model(x, e)
        n = x.shape[0]
        model_se += F.mse_loss(out, y, reduction="mean").item() * n
        input_se += F.mse_loss(x, y, reduction="mean").item() * n
        total += n
    return model_se / total, input_se / total


def main(argv=None):
    args = parse_args(argv)
    engine.configure_cpu(args.threads, args.release_memory)
    ctx = engine.Context(args.device)
    engine.seed_everything(args.seed + ctx.rank)
    train_set, val_set = make_datasets(args)
    config = model_config(args)
    model = build_hqnet(**config)
    val_loader = engine.validation_loader(val_set, args.batch_size, args.workers)

    def step_loss(net, batch):
        x = batch["input"].to(ctx.device)
        return F.mse_loss(net(x, batch["edges"].to(ctx.device)), batch["target"].to(ctx.device))

    def validate(net):
        mse, baseline = evaluate_pairs(net, val_loader, ctx.device)
        psnr = psnr_from_mse(mse * PIXELS_PER_UNIT ** 2)
        print(f"  val PSNR HQ-Net {psnr:.2f} dB, unrestored input {psnr_from_mse(baseline * PIXELS_PER_UNIT ** 2):.2f} dB",
              flush=True)
        return {"loss": mse, "metric": psnr, "input_mse": baseline,
                "input_psnr": psnr_from_mse(baseline * PIXELS_PER_UNIT ** 2)}

    meta = {"task": "hqnet", "model_name": "hqnet", "config": config,
            "data": {**dataset_description(args.data, len(train_set), len(val_set)),
                     "pairs": "hr_image crops where present, else degrade(crop) at "
                              f"{args.degrade_distance[0]}-{args.degrade_distance[1]} m, "
                              f"JPEG quality {args.jpeg_min}-{args.jpeg_max}"}}
    best = engine.fit(args, ctx, model, train_set, step_loss, validate, meta, higher_is_better=True)
    if ctx.is_main and best:
        print(f"best: epoch {best['epoch']} PSNR {best['metric']:.2f} dB -> {os.path.join(args.out, 'best.pt')}")
    ctx.close()


if __name__ == "__main__":
    main()
