#!/usr/bin/python3
"""Evaluate a classifier checkpoint (accuracy overall, per distance bin and per arm, confusion
matrices) with an SR front (none / bicubic / HQ-Net), and/or an HQ-Net checkpoint (MSE and PSNR of
HQ-Net against bicubic and the plain runtime resize). Writes JSON and Markdown.

  /usr/bin/python3 -m training.evaluate --data DATASET --split test --classifier runs/gvit/best.pt \
      --sr-model hqnet --hqnet-checkpoint runs/hqnet/best.pt --out-json eval.json --out-md eval.md
  /usr/bin/python3 -m training.evaluate --data DATASET --split test --hqnet-checkpoint runs/hqnet/best.pt --sr-only
  /usr/bin/python3 -m training.evaluate --data DATASET --split test --hand-locator runs/hand_locator/best.pt \
      --hand-classifier runs/hand_classifier/best.pt --cache CACHE     (the hand stage, train_hand.py)
      [--sr-model bicubic | --sr-model hqnet --hqnet-checkpoint runs/hqnet/best.pt]
      (hand stage with an SR front: it changes the locator's person crop only, as in urgr_node with an
      HQ-Net; the hand crop is always cut from the frame)
MSE is on pixels scaled to [0, 1]; PSNR = 10 log10(1 / MSE).
"""
import argparse
import csv
import json
import os

import numpy as np
import torch
import torch.nn.functional as F

from training.urgr_train import GESTURES
from training.urgr_train.dataset import DISTANCE_BINS, GestureDataset, HQPairDataset, distance_bin, psnr_from_mse
from training.urgr_train.engine import configure_cpu, load_checkpoint, validation_loader
from training.urgr_train import pose_cache
from training.urgr_train.models import build_classifier
from training.urgr_train.preprocess import to_pixels
from training.urgr_train.sr import DEFAULT_SR_MAX_DIAG, SR_MODES, build_front, enhance_batch, load_hqnet, trained_front
from training.urgr_train.paths import REPO, portable_path

BIN_LABELS = [f"{lo}-{hi}" for lo, hi in DISTANCE_BINS]


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True)
    parser.add_argument("--split", default="test")
    parser.add_argument("--classifier", help="classifier checkpoint (train_gvit.py best.pt)")
    parser.add_argument("--hand-locator", help="hand stage: locator checkpoint (train_hand.py --stage locator)")
    parser.add_argument("--hand-classifier", help="hand stage: classifier checkpoint (train_hand.py --stage classifier)")
    parser.add_argument("--sr-model", choices=SR_MODES,
                        help="SR front (default: the GViT classifier: none; the hand stage: the one its locator "
                             "was trained behind, train_hand.py --sr-model)")
    parser.add_argument("--hqnet-checkpoint", help="HQ-Net checkpoint: SR front and/or PSNR evaluation")
    parser.add_argument("--sr-max-diag", type=float, default=DEFAULT_SR_MAX_DIAG)
    parser.add_argument("--sr-only", action="store_true", help="only the HQ-Net PSNR/MSE evaluation")
    parser.add_argument("--crop-a", type=float, default=6.5)
    parser.add_argument("--mirror-read", choices=["model", "on", "off"], default="model",
                        help="hand stage: the locator read with its mirror image as the classifier's sidecar "
                             "says (model), or forced on / off (urgr_node's ~hand_mirror_read)")
    parser.add_argument("--cache", metavar="DIR", help="crop cache folder (as train_gvit.py --cache)")
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--device", choices=["cpu", "cuda"], default="cpu")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads (0: torch default)")
    parser.add_argument("--out-json", help="write the results here (default: print)")
    parser.add_argument("--out-md", help="write a Markdown report here")
    parser.add_argument("--out-records", metavar="CSV",
                        help="write one row per sample (image, truth, prediction, confidence, distance, arm, "
                             "background, edge cases, hand visibility): to look at the errors")
    parser.add_argument("--out-probabilities", metavar="NPY",
                        help="write the softmax probabilities, one row per record of the split in label-file order "
                             "(columns: the class order of urgr_train.GESTURES): to compare or average models sample by sample")
    args = parser.parse_args(argv)
    if args.sr_model == "hqnet" and not args.hqnet_checkpoint:
        parser.error("--sr-model hqnet needs --hqnet-checkpoint")
    if bool(args.hand_locator) != bool(args.hand_classifier):
        parser.error("the hand stage needs both --hand-locator and --hand-classifier")
    if args.classifier and args.hand_locator:
        parser.error("give --classifier or the hand stage, not both")
    if not args.sr_only and not args.classifier and not args.hand_locator:
        parser.error("give --classifier, --hand-locator + --hand-classifier, or --sr-only with --hqnet-checkpoint")
    if args.sr_only and not args.hqnet_checkpoint:
        parser.error("--sr-only needs --hqnet-checkpoint")
    # Said now, not after minutes of evaluation whose results would then be lost.
    for flag, path in (("--out-json", args.out_json), ("--out-md", args.out_md), ("--out-records", args.out_records),
                       ("--out-probabilities", args.out_probabilities)):
        folder = os.path.dirname(os.path.abspath(path)) if path else None
        if folder and not os.path.isdir(folder):
            parser.error(f"{flag} {path}: the folder {folder} does not exist")
    return args


def confusion(pairs):
    m = [[0] * len(GESTURES) for _ in GESTURES]
    for true, pred in pairs:
        m[true][pred] += 1
    return m


def accuracy_of(pairs):
    return (sum(t == p for t, p in pairs) / len(pairs)) if pairs else None


RECORD_COLUMNS = ("image", "gesture", "predicted", "confidence", "correct", "distance_m", "arm", "background",
                  "edge_cases", "hand_visible")


def write_records(path, rows, records, confidences):
    """One CSV row per evaluated sample, in `rows`' order (rows as breakdown() reads them)."""
    with open(path, "w", newline="", encoding="utf-8") as f:
        out = csv.writer(f)
        out.writerow(RECORD_COLUMNS)
        for (true, pred, distance, index, _), confidence in zip(rows, confidences):
            r = records[index]
            out.writerow([r.get("image"), GESTURES[true], GESTURES[pred], f"{confidence:.4f}", int(true == pred),
                          f"{distance:.2f}", r.get("arm") or "", r.get("background") or "",
                          ";".join(r.get("edge_cases") or []),
                          "" if r.get("hand_visible") is None else r["hand_visible"]])


def write_probabilities(path, rows, probabilities, count):
    """probabilities[k] belongs to rows[k]; written as a [count, classes] array in record order."""
    table = np.full((count, len(GESTURES)), np.nan, dtype=np.float32)
    for (_, _, _, index, _), p in zip(rows, probabilities):
        table[index] = p
    if np.isnan(table).any():
        raise RuntimeError(f"{path}: {int(np.isnan(table[:, 0]).sum())} records were not evaluated")
    np.save(path, table)


def evaluate_classifier(args, device):
    state = load_checkpoint(args.classifier)
    if state.get("task") != "classifier":
        raise SystemExit(f"{args.classifier} is not a classifier checkpoint")
    model = build_classifier(state["model_name"], **state["config"])
    model.load_state_dict(state["model"])
    model.to(device).eval()
    size = state["config"]["image_size"]
    hqnet = None
    if args.sr_model == "hqnet":
        hqnet, hq_state = load_hqnet(args.hqnet_checkpoint, device)
        if hq_state["config"]["image_size"] != size:
            raise SystemExit("HQ-Net and classifier input sizes differ")
    pose = None
    if state.get("pose_maps"):
        # Trained with train_gvit.py --pose-maps: the same pose net's keypoints, cached for this dataset.
        model_path = state["pose_maps"]["model"]
        if not os.path.isabs(model_path):  # portable_path: relative to the repository
            model_path = os.path.join(REPO, model_path)
        pose = pose_cache.load_required(args.data, model_path)
        if pose[1] != list(state["pose_maps"]["keypoints"]):
            raise SystemExit(f"{args.classifier} was trained on other keypoints than {model_path} gives")
    dataset = GestureDataset(args.data, args.split, size, a=args.crop_a,
                             interpolation="cubic" if args.sr_model == "bicubic" else "runtime",
                             with_edges=args.sr_model == "hqnet", cache_dir=args.cache,
                             cache_workers=max(1, args.workers), pose=pose)
    rows, confidences, all_probabilities = [], [], []
    with torch.no_grad():
        for batch in validation_loader(dataset, args.batch_size, args.workers):
            images = batch["image"].to(device)
            enhanced = torch.zeros(images.shape[0], dtype=torch.bool)
            if hqnet is not None:
                images, enhanced = enhance_batch(images, batch["edges"].to(device), batch["diag"].to(device),
                                                 hqnet, args.sr_max_diag)
            probabilities = F.softmax(model(images), 1).cpu()
            predictions = probabilities.argmax(1)
            confidences += probabilities.max(1).values.tolist()
            all_probabilities += probabilities.tolist()
            for i in range(len(predictions)):
                rows.append((int(batch["label"][i]), int(predictions[i]), float(batch["distance"][i]),
                             int(batch["index"][i]), bool(enhanced[i])))
    if args.out_records:
        write_records(args.out_records, rows, dataset.records, confidences)
    if args.out_probabilities:
        write_probabilities(args.out_probabilities, rows, all_probabilities, len(dataset.records))
    return {"checkpoint": portable_path(args.classifier), "model": state["model_name"], "config": state["config"],
            "sr_model": args.sr_model or "none", "sr_max_diag": args.sr_max_diag if args.sr_model == "hqnet" else None,
            "enhanced_fraction": sum(r[4] for r in rows) / len(rows), **breakdown(rows, dataset.records, confidences)}


# A gesture sample's hand counts as visible when at least this share of its box shows (hand_visible).
HAND_VISIBLE = 0.5

# Confidence thresholds for the selective rows; 0.8 is behavior.yaml's confidence_threshold.
SELECTIVE_THRESHOLDS = (0.5, 0.8, 0.9)


def selective(rows, confidences):
    """Per threshold t: the share of samples with confidence >= t (coverage), the accuracy on them,
    and how often a NONE sample was read as a gesture at >= t (what could move the robot)."""
    out = {}
    for t in SELECTIVE_THRESHOLDS:
        kept = [(r[0], r[1]) for r, c in zip(rows, confidences) if c >= t]
        none_rows = [(r, c) for r, c in zip(rows, confidences) if r[0] == 0]
        false_actions = sum(1 for r, c in none_rows if c >= t and r[1] != 0)
        out[f"{t:g}"] = {"coverage": len(kept) / max(1, len(rows)), "accuracy": accuracy_of(kept),
                         "none_read_as_gesture": false_actions / max(1, len(none_rows))}
    return out


def breakdown(rows, records, confidences=None):
    """Accuracy and confusion overall, per distance bin, per arm and per generator edge case, from
    rows (true, predicted, distance, record index, enhanced); selective rows when the top-class
    probabilities are given."""
    per_bin = {}
    for label in BIN_LABELS:
        pairs = [(t, p) for t, p, d, _, _ in rows if distance_bin(d) == label]
        per_bin[label] = {"count": len(pairs), "accuracy": accuracy_of(pairs), "confusion": confusion(pairs)}
    per_arm = {}
    for arm in ("left", "right"):
        pairs = [(t, p) for t, p, _, i, _ in rows if records[i].get("arm") == arm]
        if pairs:
            per_arm[arm] = {"count": len(pairs), "accuracy": accuracy_of(pairs)}
    per_edge_case = {}
    for name in sorted({c for r in records for c in r.get("edge_cases") or []}):
        pairs = [(t, p) for t, p, _, i, _ in rows if name in (records[i].get("edge_cases") or [])]
        per_edge_case[name] = {"count": len(pairs), "accuracy": accuracy_of(pairs)}
    # Each split has its own few photo backdrops (test's are never in training); the procedural scenes
    # (room, outdoor) are drawn by the same generator in every split. So this row tells unseen photos
    # from the rest.
    per_background = {}
    for kind in sorted({r["background_kind"] for r in records if r.get("background_kind")}):
        pairs = [(t, p) for t, p, _, i, _ in rows if records[i].get("background_kind") == kind]
        if pairs:
            per_background[kind] = {"count": len(pairs), "accuracy": accuracy_of(pairs)}
    # With only a few photos per split, one hard photo can carry the photo row: so each photo too.
    per_photo = {}
    for photo in sorted({r["background"] for r in records if r.get("background_kind") == "photo" and r.get("background")}):
        pairs = [(t, p) for t, p, _, i, _ in rows if records[i].get("background") == photo]
        if pairs:
            per_photo[photo] = {"count": len(pairs), "accuracy": accuracy_of(pairs)}
    # Gesture samples whose hand the camera sees (the generator's hand_visible, 0-1; records made by
    # older generator versions lack it): a hand behind a passer-by cannot be read from the hand crop.
    per_hand_visibility = {}
    for name, keep in (("visible (>= 0.5)", lambda v: v >= HAND_VISIBLE), ("hidden (< 0.5)", lambda v: v < HAND_VISIBLE)):
        pairs = [(t, p) for t, p, _, i, _ in rows if records[i].get("hand_visible") is not None
                 and keep(records[i]["hand_visible"])]
        if pairs:
            per_hand_visibility[name] = {"count": len(pairs), "accuracy": accuracy_of(pairs)}
    # The gesturing arm's placement (renders of figure 2: `default` or another way of doing the gesture).
    per_arm_placement = {}
    for name in sorted({r["arm_placement"] for r in records if r.get("arm_placement")}):
        pairs = [(t, p) for t, p, _, i, _ in rows if records[i].get("arm_placement") == name]
        if pairs:
            per_arm_placement[name] = {"count": len(pairs), "accuracy": accuracy_of(pairs)}
    pairs = [(t, p) for t, p, *_ in rows]
    result = {"count": len(rows), "accuracy": accuracy_of(pairs), "confusion": confusion(pairs),
              "per_distance_bin": per_bin, "per_arm": per_arm, "per_edge_case": per_edge_case,
              "per_background_kind": per_background, "per_photo": per_photo,
              "per_hand_visibility": per_hand_visibility, "per_arm_placement": per_arm_placement,
              "classes": list(GESTURES)}
    if confidences is not None:
        result["selective"] = selective(rows, confidences)
    return result


def evaluate_hand_stage(args):
    """The hand stage as the runtime runs it: (SR front on the person crop ->) located hand -> hand crop
    of the frame -> classifier."""
    from training.urgr_train.crop import box_diagonal
    from training.urgr_train.hand_dataset import HandLocatorDataset, mirror_average_of, window_radius_of
    from training.urgr_train.hand_stage import check_locator_pair, classifier_dataset, hit_rate, load_hand_checkpoint
    locator, loc_state = load_hand_checkpoint(args.hand_locator, "hand_locator")
    net, state = load_hand_checkpoint(args.hand_classifier, "hand_classifier")
    if not check_locator_pair(locator, state, args.hand_locator, args.hand_classifier):
        print(f"evaluate: {args.hand_classifier} records no locator probe; the pair is not checked", flush=True)
    side = state["hand_crop"]["side_over_box_height"]
    mirror_average = mirror_average_of(state["hand_crop"])  # the reading the classifier was fused under
    if args.mirror_read != "model":
        mirror_average = args.mirror_read == "on"
    # The SR front: the one the locator was trained behind, unless --sr-model names another (the
    # ablation rows: a front put before a locator that never saw it).
    trained = trained_front(loc_state)
    front = trained if args.sr_model is None else {"model": args.sr_model}
    if args.sr_model == "hqnet":
        front.update(hqnet_checkpoint=args.hqnet_checkpoint, max_diag=args.sr_max_diag)
    if front["model"] != trained["model"]:
        print(f"evaluate: SR front {front['model']!r} before a locator trained behind {trained['model']!r}", flush=True)
    # Read once: the SR front looks up each crop's box in the same records the datasets are made of.
    records = HandLocatorDataset.select_records(args.data, args.split, None)
    front_for, interpolation = build_front(front, locator.image_size)  # the hand stage runs on the CPU here
    enhance = front_for(records)
    max_diag = front.get("max_diag", DEFAULT_SR_MAX_DIAG)
    enhanced = [box_diagonal(r["person_box"]) < max_diag for r in records] if enhance else None
    dataset, (centres, _, _, person_logits) = classifier_dataset(
        args.data, args.split, locator, state["config"]["image_size"], side, args.crop_a, args.cache,
        window_radius=window_radius_of(state["hand_crop"]), mirror_average=mirror_average,
        interpolation=interpolation, enhance=enhance, records=records)
    rows, confidences, all_probabilities = [], [], []
    with torch.no_grad():
        for batch in validation_loader(dataset, args.batch_size, 0):
            probabilities = F.softmax(net(batch["hand"], batch["features"]), 1)
            predictions = probabilities.argmax(1)
            confidences += probabilities.max(1).values.tolist()
            all_probabilities += probabilities.tolist()
            rows += [(int(batch["label"][i]), int(predictions[i]), float(batch["distance"][i]), int(batch["index"][i]),
                      bool(enhanced[int(batch["index"][i])]) if enhanced else False) for i in range(len(predictions))]
    if args.out_records:
        write_records(args.out_records, rows, dataset.records, confidences)
    if args.out_probabilities:
        write_probabilities(args.out_probabilities, rows, all_probabilities, len(dataset.records))
    labels = torch.tensor([GESTURES.index(r["gesture"]) for r in dataset.records])
    return {"checkpoint": portable_path(args.hand_classifier), "locator_checkpoint": portable_path(args.hand_locator),
            "model": "hand stage (locator + hand classifier)", "config": state["config"], "sr_model": front["model"],
            "locator_sr_front": trained, "locator_mirror_average": mirror_average,
            "sr_max_diag": max_diag if front["model"] == "hqnet" else None,
            "enhanced_fraction": sum(r[4] for r in rows) / len(rows), "hand_hit_rate": hit_rate(dataset.records, centres, side),
            "locator_person_crop_accuracy": (person_logits.argmax(1) == labels).float().mean().item(),
            **breakdown(rows, dataset.records, confidences)}


def evaluate_sr(args, device):
    hqnet, state = load_hqnet(args.hqnet_checkpoint, device)
    size = state["config"]["image_size"]
    common = dict(size=size, a=args.crop_a, cache_dir=args.cache, cache_workers=max(1, args.workers))
    runtime = HQPairDataset(args.data, args.split, **common)
    cubic = HQPairDataset(args.data, args.split, input_interpolation="cubic", **common)
    sums = {}

    def add(kind, method, se, n):
        entry = sums.setdefault(kind, {}).setdefault(method, [0.0, 0])
        entry[0] += se
        entry[1] += n

    with torch.no_grad():
        for batch, cubic_batch in zip(validation_loader(runtime, args.batch_size, args.workers),
                                      validation_loader(cubic, args.batch_size, args.workers)):
            target = to_pixels(batch["target"]) / 255.0
            outputs = {"runtime_resize": batch["input"], "bicubic": cubic_batch["input"],
                       "hqnet": hqnet(batch["input"].to(device), batch["edges"].to(device)).cpu()}
            for method, out in outputs.items():
                se = F.mse_loss(to_pixels(out) / 255.0, target, reduction="none").mean(dim=(1, 2, 3))
                for i, kind in enumerate(batch["kind"]):
                    for k in (kind, "all"):
                        add(k, method, float(se[i]), 1)
    result = {"checkpoint": portable_path(args.hqnet_checkpoint), "image_size": size, "pairs": {}}
    for kind, methods in sums.items():
        result["pairs"][kind] = {m: {"count": n, "mse": se / n, "psnr_db": psnr_from_mse(se / n * 255.0 ** 2)}
                                 for m, (se, n) in methods.items()}
    return result


def markdown(results):
    lines = []
    c = results.get("classification")
    if c:
        mirror = ", locator read with its mirror image" if c.get("locator_mirror_average") else ""
        lines += [f"## Classification: {c['model']} with SR '{c['sr_model']}'{mirror} ({c['count']} samples)", "",
                  f"Overall accuracy: **{100 * c['accuracy']:.1f}%**"
                  + (f" (HQ-Net applied to {100 * c['enhanced_fraction']:.0f}% of crops)" if c["sr_model"] == "hqnet" else ""),
                  "", "| distance (m) | samples | accuracy |", "|---|---|---|"]
        for label, b in c["per_distance_bin"].items():
            acc = "-" if b["accuracy"] is None else f"{100 * b['accuracy']:.1f}%"
            lines.append(f"| {label} | {b['count']} | {acc} |")
        for arm, a in c["per_arm"].items():
            lines.append(f"| {arm} arm | {a['count']} | {100 * a['accuracy']:.1f}% |")
        for name, e in c.get("per_edge_case", {}).items():
            acc = "-" if e["accuracy"] is None else f"{100 * e['accuracy']:.1f}%"
            lines.append(f"| edge case: {name} | {e['count']} | {acc} |")
        for kind, b in c.get("per_background_kind", {}).items():
            lines.append(f"| background: {kind} | {b['count']} | {100 * b['accuracy']:.1f}% |")
        for photo, b in c.get("per_photo", {}).items():
            lines.append(f"| photo: {photo} | {b['count']} | {100 * b['accuracy']:.1f}% |")
        for name, b in c.get("per_hand_visibility", {}).items():
            lines.append(f"| gesturing hand {name} | {b['count']} | {100 * b['accuracy']:.1f}% |")
        for name, b in c.get("per_arm_placement", {}).items():
            lines.append(f"| arm placement: {name} | {b['count']} | {100 * b['accuracy']:.1f}% |")
        if "selective" in c:
            lines += ["", "| confidence at least | coverage | accuracy on those | NONE read as a gesture |", "|---|---|---|---|"]
            for t, v in c["selective"].items():
                acc = "-" if v["accuracy"] is None else f"{100 * v['accuracy']:.1f}%"
                lines.append(f"| {t} | {100 * v['coverage']:.1f}% | {acc} | {100 * v['none_read_as_gesture']:.1f}% |")
        if "hand_hit_rate" in c:
            lines += ["", f"Hand located (centre within a quarter of the hand crop of the labelled hand): "
                      f"{100 * c['hand_hit_rate']:.1f}% of gesture samples; the locator's own person-crop guess: "
                      f"{100 * c['locator_person_crop_accuracy']:.1f}%"]
        for title, matrix in [("all distances", c["confusion"])] + [
                (f"{k} m", c["per_distance_bin"][k]["confusion"]) for k in ("15-20", "20-25")]:
            lines += ["", f"Confusion matrix, {title} (rows: true, columns: predicted)", "",
                      "| | " + " | ".join(GESTURES) + " |", "|---" * (len(GESTURES) + 1) + "|"]
            lines += [f"| {GESTURES[i]} | " + " | ".join(str(v) for v in row) + " |" for i, row in enumerate(matrix)]
        lines.append("")
    s = results.get("super_resolution")
    if s:
        lines += [f"## Super-resolution at {s['image_size']} px", "",
                  "| pairs | method | count | MSE | PSNR (dB) |", "|---|---|---|---|---|"]
        for kind, methods in s["pairs"].items():
            for method, v in methods.items():
                lines.append(f"| {kind} | {method} | {v['count']} | {v['mse']:.5f} | {v['psnr_db']:.2f} |")
        lines.append("")
    return "\n".join(lines)


def main(argv=None):
    args = parse_args(argv)
    configure_cpu(args.threads)
    device = torch.device("cuda" if args.device == "cuda" else "cpu")
    results = {"data": portable_path(args.data), "split": args.split}
    if args.hand_locator:
        results["classification"] = evaluate_hand_stage(args)
    elif not args.sr_only:
        results["classification"] = evaluate_classifier(args, device)
    if args.hqnet_checkpoint:
        results["super_resolution"] = evaluate_sr(args, device)
    text = json.dumps(results, indent=2)
    if args.out_json:
        with open(args.out_json, "w", encoding="utf-8") as f:
            f.write(text + "\n")
    else:
        print(text)
    report = markdown(results)
    if args.out_md:
        with open(args.out_md, "w", encoding="utf-8") as f:
            f.write(report)
    print(report)


if __name__ == "__main__":
    main()
