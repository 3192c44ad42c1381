"""The training loop shared by train_hqnet.py and train_gvit.py: device and DDP setup from the
torchrun environment (WORLD_SIZE/RANK/LOCAL_RANK; gloo on CPU, NCCL on CUDA), seeded samplers,
AdamW with warm-up + cosine schedule, tqdm progress, CSV log, validation every epoch, last/best
checkpoints and resume."""
import argparse
import ctypes
import csv
import math
import os
import random
import sys
import time

import numpy as np
import torch
import torch.distributed as dist
from torch.utils.data import DataLoader, DistributedSampler, RandomSampler, SequentialSampler

try:
    from tqdm import tqdm
except ImportError:  # progress bars are a convenience; training must not depend on them
    tqdm = None

PAPER_LR = 0.00485
PAPER_BATCH = 16
PAPER_WEIGHT_DECAY = 0.0787
PAPER_DROPOUT = 0.4
LOG_FIELDS = ["epoch", "step", "phase", "loss", "val_loss", "val_metric", "lr", "elapsed_s"]


class HelpFormatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """Keeps the module docstring's layout and shows every flag's default."""


class Context:
    """Where this process trains: rank/world size, device, whether it is the logging rank."""

    def __init__(self, device_arg):
        self.world_size = int(os.environ.get("WORLD_SIZE", "1"))
        self.rank = int(os.environ.get("RANK", "0"))
        self.local_rank = int(os.environ.get("LOCAL_RANK", "0"))
        if device_arg == "cuda" and not torch.cuda.is_available():
            raise SystemExit("--device cuda: no CUDA device is available")
        if device_arg == "cuda":
            torch.cuda.set_device(self.local_rank)
            self.device = torch.device("cuda", self.local_rank)
        else:
            self.device = torch.device("cpu")
        self.distributed = self.world_size > 1
        if self.distributed:
            dist.init_process_group(backend="nccl" if device_arg == "cuda" else "gloo")
        self.is_main = self.rank == 0

    def barrier(self):
        if self.distributed:
            dist.barrier()

    def close(self):
        if self.distributed:
            dist.destroy_process_group()


def add_common_arguments(parser, default_epochs, default_lr=PAPER_LR):
    g = parser.add_argument_group("training (defaults from the paper where it gives them)")
    g.add_argument("--data", required=True, help="dataset folder with labels.jsonl")
    g.add_argument("--out", required=True, help="run folder: checkpoints, log.csv, config")
    g.add_argument("--train-split", default="train", help="records with this split train")
    g.add_argument("--val-split", default="val", help="records with this split validate")
    g.add_argument("--epochs", type=int, default=default_epochs, help="passes over the training split")
    g.add_argument("--max-steps", type=int, default=0, help="stop after this many optimiser steps (0: no limit)")
    g.add_argument("--batch-size", type=int, default=PAPER_BATCH, help="per process (paper: 16)")
    g.add_argument("--lr", type=float, default=default_lr, help=f"peak AdamW learning rate (paper: {PAPER_LR})")
    g.add_argument("--weight-decay", type=float, default=PAPER_WEIGHT_DECAY, help="AdamW weight decay (paper)")
    g.add_argument("--warmup-steps", type=int, default=200, help="linear learning-rate warm-up")
    g.add_argument("--schedule", choices=["cosine", "constant"], default="cosine", help="after warm-up")
    g.add_argument("--clip-grad", type=float, default=1.0, help="max gradient norm (0: off)")
    g.add_argument("--seed", type=int, default=0, help="seeds weights, sample order and augmentation")
    g.add_argument("--workers", type=int, default=2, help="DataLoader worker processes")
    g.add_argument("--device", choices=["cpu", "cuda"], default="cpu", help="under torchrun: cuda uses LOCAL_RANK's GPU")
    g.add_argument("--threads", type=int, default=1,
                   help="torch CPU threads per process (0: torch default). 1 is fastest on 2 shared cores: "
                        "2 OpenMP threads made a GViT step 6x slower under load (training/README.md)")
    g.add_argument("--release-memory", action="store_true",
                   help="let glibc return freed memory to the OS (its default); without this flag the heap "
                        "keeps it, which avoids the page faults that made CPU steps ~3x slower")
    g.add_argument("--resume", help="checkpoint (last.pt) to continue from")
    g.add_argument("--log-every", type=int, default=10, help="steps between train-loss rows in log.csv")
    g.add_argument("--crop-a", type=float, default=6.5, help="crop rule: margin = diag / a on every side")
    g.add_argument("--cache", metavar="DIR",
                   help="crop cache folder (e.g. data/cache): frames are decoded once into the regions "
                        "the crops can touch, built here when missing or stale (training/cache_crops.py); "
                        "the crops are the same bytes as without it")
    g.add_argument("--no-augment", action="store_true", help="disable box jitter / flip / photometric jitter")
    g.add_argument("--no-progress", action="store_true", help="no tqdm progress bar")


def int_list(text):
    try:
        return [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None


def float_list(text):
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected comma-separated finite numbers, got {text!r}")
    return values


# glibc mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD, _M_MMAP_MAX = -1, -4
_REFERENCE_BLAS = "/blas/libblas.so"  # Debian's reference BLAS lives in .../blas/; OpenBLAS in .../openblas-*/


def add_locator_check_args(parser, data_help):
    """The options of the scripts that join hand locators into one (soup_locator.py,
    ensemble_locators.py) and check the result on the validation split: its data, crop rule, hit-rate
    crop and read."""
    from .hand_models import DEFAULT_HAND_SIDE
    parser.add_argument("--data", help=data_help)
    parser.add_argument("--cache", help="crop cache folder (as train_hand.py)")
    parser.add_argument("--val-split", default="val")
    parser.add_argument("--crop-a", type=float, default=6.5, help="the person crop rule's a")
    parser.add_argument("--hand-side", type=float, default=DEFAULT_HAND_SIDE,
                        help="hand crop side / box height for the hit rate (train_hand.py's locator metric)")
    parser.add_argument("--mirror-average", action="store_true",
                        help="validate under the mirror read (as the shipped classifier reads its locator)")
    parser.add_argument("--threads", type=int, default=1)


def configure_cpu(threads, release_memory=False):
    """CPU settings measured to matter on the 2-core machine (training/README.md, 'Speed on a CPU'):
    - torch threads (1 by default);
    - keep freed memory in the heap: the nets' activations are tens of MB per tensor, which glibc
      gets from mmap and returns on free, so every op page-faults its output in again (a 16->64
      1x1 conv at batch 16: 550 ms with the faults, 11 ms without). No mmap + no trim makes the
      heap reuse the pages; the peak footprint is the same. Inherited by DataLoader workers.
    - warns when torch runs on Debian's reference BLAS (the transformer's matmuls ~20x slower)."""
    if threads > 0:
        torch.set_num_threads(threads)
    if not release_memory and sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL("libc.so.6")
            libc.mallopt(_M_MMAP_MAX, 0)
            libc.mallopt(_M_TRIM_THRESHOLD, 2 ** 31 - 1)
        except (OSError, AttributeError):  # not glibc: nothing to tune
            pass
    blas = loaded_blas()
    if blas and _REFERENCE_BLAS in blas:
        print(f"warning: torch uses the reference BLAS {blas}; training is ~2x slower than with OpenBLAS "
              f"(apt-get install libopenblas0-openmp, listed in scripts/install_deps.sh)", file=sys.stderr)


def loaded_blas():
    """Path of the libblas this process has mapped (Linux), None if unknown."""
    try:
        with open("/proc/self/maps", encoding="utf-8") as maps:
            for line in maps:
                path = line.split()[-1]
                if "libblas.so" in path or "libopenblas" in path:
                    return os.path.realpath(path)
    except OSError:
        pass
    return None


def seed_everything(seed):
    random.seed(seed)
    np.random.seed(seed % (2 ** 32))
    torch.manual_seed(seed)


class EpochSampler:
    """A sampler per epoch: DistributedSampler under DDP, else a RandomSampler seeded by
    (seed, epoch), so a resumed run sees the same order."""

    def __init__(self, dataset, ctx, seed, shuffle=True):
        self.dataset, self.ctx, self.seed, self.shuffle = dataset, ctx, seed, shuffle
        self.distributed_sampler = (DistributedSampler(dataset, num_replicas=ctx.world_size, rank=ctx.rank,
                                                       shuffle=shuffle, seed=seed) if ctx.distributed else None)

    def for_epoch(self, epoch):
        if self.distributed_sampler is not None:
            self.distributed_sampler.set_epoch(epoch)
            return self.distributed_sampler
        if not self.shuffle:
            return SequentialSampler(self.dataset)
        return RandomSampler(self.dataset, generator=torch.Generator().manual_seed(self.seed * 1000003 + epoch))


def make_loader(dataset, batch_size, sampler, workers, drop_last):
    return DataLoader(dataset, batch_size=batch_size, sampler=sampler, num_workers=workers,
                      drop_last=drop_last, pin_memory=False, persistent_workers=False)


def validation_loader(dataset, batch_size, workers):
    """The whole validation set in order (validation runs on the logging rank only)."""
    return make_loader(dataset, batch_size, SequentialSampler(dataset), workers, drop_last=False)


def learning_rate_factor(step, warmup, total, schedule):
    if warmup > 0 and step < warmup:
        return (step + 1) / warmup
    if schedule == "constant" or total <= warmup:
        return 1.0
    progress = min(1.0, (step - warmup) / max(1, total - warmup))
    return 0.5 * (1.0 + math.cos(math.pi * progress))


class CsvLog:
    def __init__(self, path, append):
        self.path = path
        new = not (append and os.path.exists(path))
        self.file = open(path, "w" if new else "a", newline="", encoding="utf-8")
        self.writer = csv.DictWriter(self.file, fieldnames=LOG_FIELDS)
        if new:
            self.writer.writeheader()

    def row(self, **values):
        self.writer.writerow({k: values.get(k, "") for k in LOG_FIELDS})
        self.file.flush()

    def close(self):
        self.file.close()


def save_checkpoint(path, **payload):
    tmp = path + ".tmp"
    torch.save(payload, tmp)
    os.replace(tmp, path)


def load_checkpoint(path):
    if not os.path.isfile(path):
        raise SystemExit(f"checkpoint not found: {path}")
    try:
        return torch.load(path, map_location="cpu")
    except Exception as err:  # a truncated or foreign file: say which
        raise SystemExit(f"cannot read checkpoint {path}: {err}") from None


def unwrap(model):
    return model.module if hasattr(model, "module") else model


def fit(args, ctx, model, train_set, step_loss, validate, meta, higher_is_better):
    """Trains `model` on train_set. step_loss(model, batch) -> scalar loss tensor; validate(model) ->
    {'loss': float, 'metric': float} on the logging rank. meta (model name, config, data
    description) is stored in every checkpoint for export. Returns the best validation record."""
    os.makedirs(args.out, exist_ok=True)
    model.to(ctx.device)
    optimiser = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=args.weight_decay)
    start_epoch, step, best = 0, 0, None
    if args.resume:
        state = load_checkpoint(args.resume)
        model.load_state_dict(state["model"])
        optimiser.load_state_dict(state["optimiser"])
        start_epoch, step, best = state["epoch"] + 1, state["step"], state.get("best")
    if ctx.distributed:
        model = torch.nn.parallel.DistributedDataParallel(
            model, device_ids=[ctx.local_rank] if ctx.device.type == "cuda" else None)
    sampler = EpochSampler(train_set, ctx, args.seed)
    steps_per_epoch = max(1, len(train_set) // (args.batch_size * ctx.world_size))
    total_steps = args.epochs * steps_per_epoch
    if args.max_steps:
        total_steps = min(total_steps, args.max_steps)
    log = CsvLog(os.path.join(args.out, "log.csv"), append=bool(args.resume)) if ctx.is_main else None
    started = time.time()
    stop = step >= total_steps
    for epoch in range(start_epoch, args.epochs):
        if stop:
            break
        train_set.set_epoch(epoch)
        loader = make_loader(train_set, args.batch_size, sampler.for_epoch(epoch), args.workers,
                             drop_last=len(train_set) >= args.batch_size * ctx.world_size)
        model.train()
        show = ctx.is_main and tqdm is not None and not args.no_progress
        bar = tqdm(loader, desc=f"epoch {epoch}", leave=False, dynamic_ncols=True) if show else loader
        running, count = 0.0, 0
        for batch in bar:
            factor = learning_rate_factor(step, args.warmup_steps, total_steps, args.schedule)
            for group in optimiser.param_groups:
                group["lr"] = args.lr * factor
            loss = step_loss(model, batch)
            if not torch.isfinite(loss):
                raise SystemExit(f"training diverged: loss {loss.item()} at step {step}; lower --lr")
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            if args.clip_grad > 0:
                torch.nn.utils.clip_grad_norm_(model.parameters(), args.clip_grad)
            optimiser.step()
            step += 1
            running += loss.item()
            count += 1
            if show:
                bar.set_postfix(loss=f"{loss.item():.4f}", lr=f"{args.lr * factor:.2e}")
            if log and step % args.log_every == 0:
                log.row(epoch=epoch, step=step, phase="train", loss=f"{running / count:.6f}",
                        lr=f"{args.lr * factor:.6g}", elapsed_s=f"{time.time() - started:.1f}")
                running, count = 0.0, 0
            if step >= total_steps:
                stop = True
                break
        if show:
            bar.close()
        record = None
        if ctx.is_main:
            unwrap(model).eval()
            with torch.no_grad():
                record = validate(unwrap(model))
            record = {"epoch": epoch, "step": step, **record}
            improved = best is None or (record["metric"] > best["metric"] if higher_is_better
                                        else record["metric"] < best["metric"])
            if improved:
                best = record
            log.row(epoch=epoch, step=step, phase="val", val_loss=f"{record['loss']:.6f}",
                    val_metric=f"{record['metric']:.6f}", elapsed_s=f"{time.time() - started:.1f}")
            payload = dict(model=unwrap(model).state_dict(), optimiser=optimiser.state_dict(), epoch=epoch,
                           step=step, best=best, args=vars(args), **meta)
            save_checkpoint(os.path.join(args.out, "last.pt"), **payload, val=record)
            if improved:
                save_checkpoint(os.path.join(args.out, "best.pt"), **payload, val=record)
            print(f"epoch {epoch} step {step}: val loss {record['loss']:.5f} metric {record['metric']:.5f}"
                  f"{' (best)' if improved else ''}", flush=True)
        ctx.barrier()
    if log:
        log.close()
    return best
