#!/usr/bin/python3
"""Train the hand stage (training/README.md 'Hand stage'): the two-stage recogniser that finds the
gesturing hand in the person crop, then classifies a crop of the frame around it.

  1. locator:    /usr/bin/python3 -m training.train_hand --stage locator --data DATASET --out runs/hand_locator --cache CACHE
  2. classifier: /usr/bin/python3 -m training.train_hand --stage classifier --data DATASET --out runs/hand_classifier \
                     --cache CACHE --locator runs/hand_locator/best.pt
  3. numbers:    /usr/bin/python3 -m training.evaluate --data DATASET --split test --cache CACHE \
                     --hand-locator runs/hand_locator/best.pt --hand-classifier runs/hand_classifier/best.pt
The locator learns the hand's position (a heat map over the crop, cross-entropy against a Gaussian at
the labelled `hand_box` centre) and a person-crop gesture guess; the classifier trains on the
locator's own predictions (half the time the true centre), jittered, so it sees what the runtime
sees. best.pt keeps the highest validation metric: the locator's hand hit rate, the classifier's
accuracy. Under torchrun the scripts' DDP applies (engine.py)."""
import argparse
import os

import torch
import torch.nn.functional as F

from training.urgr_train import GESTURES, engine
from training.urgr_train.export import hand_crop_block
from training.urgr_train.hand_dataset import HandLocatorDataset
from training.urgr_train.hand_models import (DEFAULT_HAND_CLASSIFIER as DC, DEFAULT_HAND_LOCATOR as DL,
                                    DEFAULT_GVIT_LOCATOR, DEFAULT_GVIT_TRUNK, DEFAULT_HAND_SIDE, FUSIONS, POOLS, TRUNKS,
                                    build_hand_classifier, build_hand_locator)
from training.urgr_train.hand_stage import (HIT_RADIUS, classifier_dataset, load_hand_checkpoint, locator_record,
                                   locator_scores, probe_difference)
from training.urgr_train.onnx_import import calibrate_batchnorm
from training.urgr_train.onnx_tools import sha256_of
from training.urgr_train.sr import DEFAULT_SR_MAX_DIAG, SR_MODES, build_front, dataset_description, trained_front


# Batches of training crops whose statistics an imported model's BatchNorms take (calibrate_imported).
CALIBRATION_BATCHES = 20


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=engine.HelpFormatter)
    parser.add_argument("--stage", choices=["locator", "classifier"], required=True)
    engine.add_common_arguments(parser, default_epochs=4, default_lr=0.002)
    # Small conv nets: batch 32 and weight decay 1e-4 (what the first hand-stage prototype trained with), not GViT's.
    parser.set_defaults(batch_size=32, weight_decay=1e-4, workers=0)
    h = parser.add_argument_group("hand stage")
    h.add_argument("--init-from", metavar="CHECKPOINT",
                   help="start from this checkpoint's weights (same stage and architecture; optimiser, epoch and "
                        "schedule start afresh, unlike --resume): e.g. a locator trained on fewer records, or "
                        "an exported model with its sidecar (models/hand_locator.onnx: fine-tune the shipped one)")
    h.add_argument("--init-member", type=int, metavar="K",
                   help="locator: with --init-from a locator ensemble (models/hand_locator.onnx), start from its "
                        "member K (0-based) alone; the member's own guess is taken from the ensemble's (the mean "
                        "of the members': K's columns x the member count, the mean bias); an exported ensemble "
                        "has no heat-map head for a member without weight in its heat map, so that head starts "
                        "at random")
    h.add_argument("--locator", help="locator checkpoint (train_hand.py --stage locator best.pt), for --stage classifier")
    h.add_argument("--locator-size", type=int, default=DL["image_size"], help="locator input (person crop) size")
    h.add_argument("--stem-channels", type=engine.int_list, default=DL["stem_channels"], help="locator: to the heat-map grid")
    h.add_argument("--deep-channels", type=engine.int_list, default=DL["deep_channels"], help="locator: to the features")
    h.add_argument("--hand-size", type=int, default=DC["image_size"], help="classifier input (hand crop) size")
    h.add_argument("--hand-channels", type=engine.int_list, default=DC["channels"], help="classifier trunk")
    h.add_argument("--hand-pool", choices=POOLS, default="mean",
                   help="classifier: how the trunk's cells are pooled (attention: softmax-weighted by a 1x1 conv)")
    h.add_argument("--locator-arch", choices=["cnn", "gvit"], default="cnn",
                   help="locator: the CNN, or the paper's GViT (pixel graph, graph convs, a ViT) with the same outputs")
    h.add_argument("--gvit-readout", choices=["mean", "heat"], default="mean",
                   help="--locator-arch gvit: the features are the tokens' mean, or also their mean weighted by "
                        "the heat map (the tokens at the hand)")
    h.add_argument("--hand-trunk", choices=TRUNKS, default="cnn",
                   help="classifier: what reads the hand crop (gvit: the paper's GViT front, pixel graph + ViT)")
    h.add_argument("--gvit-dim", type=int, default=DEFAULT_GVIT_TRUNK["dim"],
                   help="--locator-arch gvit or --hand-trunk gvit: ViT width")
    h.add_argument("--gvit-depth", type=int, default=DEFAULT_GVIT_TRUNK["depth"], help="... its depth")
    h.add_argument("--gvit-patch", type=int, default=DEFAULT_GVIT_TRUNK["patch"], help="... the conv into the ViT (kernel = stride)")
    h.add_argument("--gvit-gcn-channels", type=engine.int_list, default=DEFAULT_GVIT_TRUNK["gcn_channels"],
                   help="... the two graph-conv layers' widths")
    h.add_argument("--hidden", type=int, default=DC["hidden"], help="classifier head width")
    h.add_argument("--dropout", type=float, default=DC["dropout"], help="classifier head dropout")
    h.add_argument("--hand-side", type=float, default=DEFAULT_HAND_SIDE, help="hand crop side / person box height")
    h.add_argument("--sr-model", choices=SR_MODES, default="none",
                   help="locator: the SR front its person crops pass through, as at run time (none: the runtime "
                        "resize; bicubic: bicubic resize; hqnet: HQ-Net on far users, after augmentation)")
    h.add_argument("--hqnet-checkpoint", help="locator, --sr-model hqnet: HQ-Net checkpoint (train_hqnet.py best.pt)")
    h.add_argument("--sr-max-diag", type=float, default=DEFAULT_SR_MAX_DIAG,
                   help="locator, --sr-model hqnet: HQ-Net runs on crops whose person box diagonal is under this (px)")
    h.add_argument("--heat-weight", type=float, default=1.0, help="locator: weight of the heat-map loss")
    h.add_argument("--teacher", metavar="CHECKPOINT",
                   help="locator: distil this locator's gesture guess into the one trained (e.g. the shipped "
                        "two-locator ensemble, models/hand_locator.onnx, into one locator of one locator's cost): "
                        "the teacher reads the same augmented crops")
    h.add_argument("--distill-weight", type=float, default=1.0,
                   help="locator, --teacher: weight of the distillation loss (T^2 KL of the tempered guesses)")
    h.add_argument("--distill-temperature", type=float, default=2.0, help="locator, --teacher: the temperature T")
    h.add_argument("--true-centre-fraction", type=float, default=0.5,
                   help="classifier: share of training crops around the labelled hand instead of the located one")
    h.add_argument("--centre-jitter", type=float, default=0.12, help="classifier: centre noise, x crop side (sigma)")
    h.add_argument("--centre-window", type=int, default=0,
                   help="classifier: the located centre is the softmax-weighted mean of the heat map's cells within "
                        "this many cells of the peak (0: the peak cell's centre); hand_dataset.heat_peak_point")
    h.add_argument("--no-hand-flip", action="store_true", help="classifier: no horizontal flips of the hand crop")
    h.add_argument("--mirror-average", action="store_true",
                   help="classifier: read the locator as the mean of the person crop and its mirror image for its "
                        "centres and features (hand_stage.run_locator), in training and validation, and write that "
                        "reading to the checkpoint's hand_crop block, so the runtime reads it the same way")
    h.add_argument("--aux-weight", type=float, default=0.5,
                   help="classifier: weight of the hand-only auxiliary head's loss (0: no auxiliary head)")
    h.add_argument("--fusion", choices=FUSIONS, default=DC["fusion"],
                   help="classifier: how hand crop and locator features combine (hand_models.FUSIONS)")
    h.add_argument("--no-person-head-init", action="store_true",
                   help="classifier, --fusion sum: start the person head at random (or as --init-from's), not as the "
                        "locator's guess")
    h.add_argument("--feature-drop", type=float, default=0.3,
                   help="classifier: share of samples whose locator features are zeroed in training")
    args = parser.parse_args(argv)
    if args.stage == "classifier" and not args.locator:
        parser.error("--stage classifier needs --locator")
    if args.sr_model != "none" and args.stage != "locator":
        parser.error("--sr-model is a locator option (fuse_hand.py and evaluate.py take the same front)")
    if (args.sr_model == "hqnet") != bool(args.hqnet_checkpoint):
        parser.error("--sr-model hqnet and --hqnet-checkpoint go together")
    if args.teacher and args.stage != "locator":
        parser.error("--teacher is a locator option")
    if args.teacher and not (args.distill_weight > 0 and args.distill_temperature > 0):
        parser.error("--distill-weight and --distill-temperature must be > 0")
    if args.init_member is not None and not (args.stage == "locator" and args.init_from):
        parser.error("--init-member goes with --stage locator and --init-from (a locator ensemble)")
    if args.mirror_average and args.stage != "classifier":
        parser.error("--mirror-average is a classifier option (the locator is trained on mirrored crops anyway)")
    return args


def ensemble_member_state(ensemble, state, member, checkpoint):
    """The checkpoint dict of member `member` of a LocatorEnsemble checkpoint `state` (net `ensemble`),
    as one locator's: its own guess rebuilt from the ensemble's mean guess (LocatorEnsemble.set_mean_guess
    inverted: the member's columns x the member count; the bias, which only the mean of is stored, the
    ensemble's). An exported ensemble has no heat-map head for a member without heat-map weight: that
    member keeps the random head it was built with."""
    members = state["config"]["members"]
    if not 0 <= member < len(members):
        raise SystemExit(f"--init-member {member}: {checkpoint} has {len(members)} members (0-{len(members) - 1})")
    net = ensemble.members[member]
    start = sum(m.feature_size for m in ensemble.members[:member])
    with torch.no_grad():
        net.cls.weight.copy_(ensemble.cls.weight[:, start:start + net.feature_size] * len(members))
        net.cls.bias.copy_(ensemble.cls.bias)
    if not ensemble.heatmap_weights[member] and state.get("imported_from"):  # the export drops the unread head
        print(f"member {member} of {checkpoint} has no weight in its heat map: its heat-map head starts at random",
              flush=True)
    out = {k: v for k, v in state.items() if k not in ("model", "config", "ensemble")}
    out.update(config=dict(members[member]), model=net.state_dict(), val=None,
               ensemble_member={"checkpoint": checkpoint, "member": member})
    return out


def warm_start(model, checkpoint, task, config, member=None):
    """Loads the weights of `checkpoint` (with `member`: that member of a locator ensemble) into `model`
    and returns the checkpoint (None without one); refuses another task or architecture."""
    if not checkpoint:
        return None
    net, state = load_hand_checkpoint(checkpoint, task)
    if member is not None:
        if "members" not in state["config"]:
            raise SystemExit(f"--init-member: {checkpoint} is one locator, not an ensemble")
        state = ensemble_member_state(net, state, member, checkpoint)
    defaults = DL if task == "hand_locator" else DC  # checkpoints of older runs lack later keys (fusion)
    if dict(defaults, **state["config"]) != dict(defaults, **config):
        raise SystemExit(f"--init-from {checkpoint}: its architecture {state['config']} differs from this run's {config}")
    model.load_state_dict(state["model"])
    print(f"initialised from {checkpoint} (epoch {state.get('epoch')}, val {(state.get('val') or {}).get('metric')})", flush=True)
    return state


def trained_on_locator(state, locator, locator_path):
    """Whether the classifier checkpoint `state` was trained on this locator's features: by the
    locator probe it recorded (hand_stage.locator_probe; also across a locator's .pt and its export),
    else, for checkpoints that predate the probe, by the locator's path."""
    recorded = state.get("locator") or {}
    if recorded.get("probe") is not None:
        difference, allowed = probe_difference(locator, recorded["probe"])
        return difference <= allowed
    return recorded.get("checkpoint") == os.path.abspath(locator_path)


def calibrate_imported(model, start, dataset, batch_size, inputs_of):
    """A warm start from an exported .onnx has identity BatchNorms (the export folded them): give them
    the statistics of this run's training crops before training mode normalises by the batch
    (onnx_import.calibrate_batchnorm; the eval-mode function is unchanged)."""
    if start is None or not start.get("imported_from"):
        return
    loader = torch.utils.data.DataLoader(dataset, batch_size=batch_size, shuffle=True,
                                         generator=torch.Generator().manual_seed(0))
    n = calibrate_batchnorm(model, (inputs_of(batch) for batch in loader), max_batches=CALIBRATION_BATCHES)
    print(f"BatchNorm statistics of the imported model measured on {n} training batches", flush=True)


def distillation_loss(student_logits, teacher_logits, temperature):
    """Hinton et al.'s soft-target loss: T^2 KL(softmax(teacher / T) || softmax(student / T)), batch mean;
    the T^2 keeps its gradients the size of a cross-entropy's as T changes."""
    teacher = F.softmax(teacher_logits / temperature, 1)
    return F.kl_div(F.log_softmax(student_logits / temperature, 1), teacher, reduction="batchmean") * temperature ** 2


def load_teacher(path, cfg, device):
    """(frozen eval-mode teacher locator, its record for the checkpoint); refuses a teacher whose input
    differs from the student's or that was trained behind an SR front."""
    teacher, state = load_hand_checkpoint(path, "hand_locator")
    if teacher.image_size != cfg["image_size"]:
        raise SystemExit(f"--teacher {path}: input {teacher.image_size} px, the student's is {cfg['image_size']}")
    if (state.get("sr_front") or {"model": "none"}).get("model", "none") != "none":
        raise SystemExit(f"--teacher {path}: trained behind an SR front; distil from a plain-crop locator")
    for p in teacher.parameters():
        p.requires_grad_(False)
    return teacher.eval().to(device), {"checkpoint": os.path.abspath(path), "sha256": sha256_of(path),
                                       "config": state["config"], "val": state.get("val")}


def gvit_sizes(args):
    """The GViT sizes the --gvit-* flags set (the locator's and the hand trunk's alike)."""
    return {"dim": args.gvit_dim, "depth": args.gvit_depth, "patch": args.gvit_patch,
            "gcn_channels": list(args.gvit_gcn_channels)}


def train_locator(args, ctx):
    cfg = {"image_size": args.locator_size, "stem_channels": list(args.stem_channels),
           "deep_channels": list(args.deep_channels)}
    if args.locator_arch == "gvit":
        cfg = {"arch": "gvit", "image_size": args.locator_size,
               "gvit": dict(DEFAULT_GVIT_LOCATOR, **gvit_sizes(args), readout=args.gvit_readout)}
    model = build_hand_locator(**cfg)
    start = warm_start(model, args.init_from, "hand_locator", cfg, args.init_member)
    sr_front = {"model": args.sr_model}
    if args.sr_model == "hqnet":
        sr_front.update(hqnet_checkpoint=os.path.abspath(args.hqnet_checkpoint), max_diag=args.sr_max_diag)
    # HQ-Net (frozen) runs after the augmentation (photometric jitter, flip), since at run time it
    # sees the camera's crop; whether it runs follows the record's box, not the jittered one.
    front_for, interpolation = build_front(sr_front, args.locator_size, ctx.device)
    common = dict(size=args.locator_size, grid=model.grid, a=args.crop_a, seed=args.seed, cache_dir=args.cache,
                  cache_workers=max(1, args.workers), interpolation=interpolation)
    train_set = HandLocatorDataset(args.data, args.train_split, augment=not args.no_augment, **common)
    val_set = HandLocatorDataset(args.data, args.val_split, augment=False, **common)
    train_front, val_front = front_for(train_set.records), front_for(val_set.records)
    calibrate_imported(model, start, train_set, args.batch_size,
                       lambda b: (b["image"] if train_front is None else train_front(b["image"], b["index"]),))
    teacher, teacher_record = load_teacher(args.teacher, cfg, ctx.device) if args.teacher else (None, None)

    def step_loss(net, batch):
        images = batch["image"] if train_front is None else train_front(batch["image"], batch["index"])
        heat, logits, _ = net(images)
        has = batch["has_hand"]
        heat_loss = -(batch["heat"][has] * F.log_softmax(heat[has], 1)).sum(1).mean() if has.any() else heat.sum() * 0
        loss = args.heat_weight * heat_loss + F.cross_entropy(logits, batch["label"])
        if teacher is not None:
            with torch.no_grad():
                teacher_logits = teacher(images)[1]
            loss = loss + args.distill_weight * distillation_loss(logits, teacher_logits, args.distill_temperature)
        return loss

    def validate(net):
        scores = locator_scores(net, val_set, args.hand_side, enhance=val_front)
        print(f"  locator val: hand hit rate {scores['metric']:.4f}, "
              f"person-crop accuracy {scores['person_crop_accuracy']:.4f}", flush=True)
        return scores

    meta = {"task": "hand_locator", "kind": "hand_locator", "config": cfg, "classes": list(GESTURES),
            "hit_radius": HIT_RADIUS, "sr_front": sr_front,
            "teacher": None if teacher_record is None else dict(teacher_record, weight=args.distill_weight,
                                                                 temperature=args.distill_temperature),
            "data": dataset_description(args.data, len(train_set), len(val_set))}
    return engine.fit(args, ctx, model, train_set, step_loss, validate, meta, higher_is_better=True)


def train_classifier(args, ctx):
    locator, loc_state = load_hand_checkpoint(args.locator, "hand_locator")
    cfg = {"image_size": args.hand_size, "channels": list(args.hand_channels), "features": locator.feature_size,
           "hidden": args.hidden, "dropout": args.dropout, "aux_head": args.aux_weight > 0, "fusion": args.fusion,
           "pool": args.hand_pool}
    if args.hand_trunk != "cnn":
        cfg.update(trunk=args.hand_trunk, gvit=dict(DEFAULT_GVIT_TRUNK, **gvit_sizes(args)))
    model = build_hand_classifier(**cfg)
    start = warm_start(model, args.init_from, "hand_classifier", cfg)
    # A warm start keeps its person head only when it was trained on this locator's features; on
    # another locator's (e.g. one trained longer) the head starts again as that locator's own guess.
    same_locator = start is not None and trained_on_locator(start, locator, args.locator)
    if args.fusion in ("sum", "late") and not args.no_person_head_init and not same_locator:
        model.init_person_head(locator)
        if start is not None:
            print(f"person head re-initialised from {args.locator}: --init-from was trained on another locator", flush=True)
    # The locator's centres and features come from behind the SR front it was trained behind.
    front_for, interpolation = build_front(trained_front(loc_state), locator.image_size)

    def front_options(split):
        records = HandLocatorDataset.select_records(args.data, split, None)
        return dict(records=records, enhance=front_for(records), interpolation=interpolation)
    common = dict(a=args.crop_a, cache_dir=args.cache)
    train_set, _ = classifier_dataset(args.data, args.train_split, locator, args.hand_size, args.hand_side,
                                      augment=not args.no_augment, seed=args.seed,
                                      true_centre_fraction=args.true_centre_fraction,
                                      centre_jitter=args.centre_jitter, flip=not args.no_hand_flip,
                                      window_radius=args.centre_window, mirror_average=args.mirror_average,
                                      **front_options(args.train_split), **common)
    val_set, _ = classifier_dataset(args.data, args.val_split, locator, args.hand_size, args.hand_side,
                                    window_radius=args.centre_window, mirror_average=args.mirror_average,
                                    **front_options(args.val_split), **common)
    val_loader = engine.validation_loader(val_set, 64, 0)
    calibrate_imported(model, start, train_set, args.batch_size, lambda b: (b["hand"], b["features"]))

    def step_loss(net, batch):
        logits, hand_logits = net(batch["hand"], batch["features"], True, args.feature_drop)
        loss = F.cross_entropy(logits, batch["label"])
        if hand_logits is not None:
            loss = loss + args.aux_weight * F.cross_entropy(hand_logits, batch["label"])
        return loss

    def validate(net):
        total, correct, loss = 0, 0, 0.0
        for batch in val_loader:
            logits = net(batch["hand"], batch["features"])
            loss += F.cross_entropy(logits, batch["label"], reduction="sum").item()
            correct += (logits.argmax(1) == batch["label"]).sum().item()
            total += batch["label"].numel()
        return {"loss": loss / total, "metric": correct / total}

    meta = {"task": "hand_classifier", "kind": "hand_classifier", "config": cfg, "classes": list(GESTURES),
            "hand_crop": hand_crop_block(args.hand_side, args.centre_window, args.mirror_average),
            "locator": locator_record(locator, loc_state, args.locator),
            "data": dataset_description(args.data, len(train_set), len(val_set))}
    return engine.fit(args, ctx, model, train_set, step_loss, validate, meta, higher_is_better=True)


def main(argv=None):
    args = parse_args(argv)
    engine.configure_cpu(args.threads, args.release_memory)
    ctx = engine.Context(args.device)
    engine.seed_everything(args.seed + ctx.rank)
    best = train_locator(args, ctx) if args.stage == "locator" else train_classifier(args, ctx)
    if ctx.is_main and best:
        print(f"best: epoch {best['epoch']} metric {best['metric']:.4f} -> {os.path.join(args.out, 'best.pt')}")
    ctx.close()


if __name__ == "__main__":
    main()
