#!/usr/bin/python3
"""The reference pipeline for urgr_bench --reference: the same models run the way the paper authors' public Python
code runs them -- the detector through cv2.dnn with decoding in numpy, one full-frame detector pass
per frame, the crops and image handling in Python, the nets in PyTorch eager -- over the same frames
as urgr_bench, so that the speed ratio compares implementations, not models.

  /usr/bin/python3 -m scripts.reference_pipeline [--models DIR] --source DIR_OR_VIDEO [--frames N]
                                                 [--warmup N] [--threads N]

The gesture stage is the models folder's:
- the hand stage when it has hand_locator.json and hand_classifier.json: the best-scoring person's crop
  (the locator sidecar's crop rule) -> HandLocator -> its heat map's peak (the classifier sidecar's
  hand_crop.centre: the arg-max cell, or the weighted mean of the cells around it) -> the square hand
  crop of the frame (the classifier sidecar's "hand_crop": side = side_over_box_height x box height,
  edge pixels repeated past the frame) -> HandClassifier (hand crop + locator features) -> softmax;
  stages crop (the person crop), hand_loc (locator, peak, hand crop: what urgr_bench's hand_loc
  holds) and hand_cls (classifier, softmax);
- else HQ-Net / GViT when hqnet.json / gvit.json are there (stages hqnet, gvit);
- else the detector alone.
Each net is rebuilt from its sidecar's "architecture" block; weights come from the checkpoint the
sidecar names ("training.checkpoint") when it exists, else they are random -- the timing is the same
either way; the script prints which. Prints per-stage medians and, last, one JSON line with "fps",
"weights", "frames_with_person" and per stage its median, p95 and count (the frames it ran on).
"""
import argparse
import glob
import json
import math
import os
import statistics
import time

import cv2
import numpy as np
import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
from training.urgr_train import models as net_models
from training.urgr_train.crop import crop_hand, crop_person, crop_rect, hand_rect
from training.urgr_train.hand_dataset import heat_peak_point, mirror_average_of, window_radius_of
from training.urgr_train.hand_models import build_hand_classifier, build_hand_locator
from training.urgr_train.hand_stage import run_locator


def fail(message):
    raise SystemExit("reference_pipeline: " + message)


def load_frames(source, count):
    if source and os.path.isdir(source):
        files = sorted(glob.glob(os.path.join(source, "*.jpg")) + glob.glob(os.path.join(source, "*.png")))[:count]
        frames = [cv2.imread(f) for f in files]
    elif source:
        capture = cv2.VideoCapture(source)
        frames = []
        while len(frames) < count:
            ok, frame = capture.read()
            if not ok:
                break
            frames.append(frame)
    else:
        fail("--source is required")
    if not frames:
        fail("no frames in %s" % source)
    return [cv2.imencode(".jpg", f)[1] for f in frames]


def read_sidecar(path, *keys):
    """The sidecar at `path` as a dict; a missing, unreadable or incomplete one is a clear error."""
    try:
        with open(path) as f:
            sidecar = json.load(f)
    except (OSError, ValueError) as err:
        fail("cannot read model sidecar %s: %s" % (path, err))
    if not isinstance(sidecar, dict):
        fail("model sidecar %s: not a JSON object" % path)
    for key in keys:
        block = sidecar
        for part in key.split("."):
            if not isinstance(block, dict) or part not in block:
                fail("model sidecar %s: no \"%s\"" % (path, key))
            block = block[part]
    return sidecar


class Detector:
    def __init__(self, onnx_path, score_threshold=0.35, nms_threshold=0.5):
        self.sidecar = read_sidecar(os.path.splitext(onnx_path)[0] + ".json", "input", "output")
        try:
            self.net = cv2.dnn.readNetFromONNX(onnx_path)
        except cv2.error as err:
            fail("cannot load detector %s: %s" % (onnx_path, err))
        self.inp = self.sidecar["input"]
        self.out = self.sidecar["output"]
        self.score_threshold, self.nms_threshold = score_threshold, nms_threshold

    def __call__(self, frame):
        size = (self.inp["width"], self.inp["height"])
        image = cv2.resize(frame, size).astype(np.float32)
        image = (image * self.inp["scale"] - np.array(self.inp["mean"], np.float32)) / np.array(self.inp["std"], np.float32)
        self.net.setInput(image.transpose(2, 0, 1)[None])
        outputs = dict(zip(self.out["names"], self.net.forward(self.out["names"])))
        boxes, scores = [], []
        bins = np.arange(self.out["reg_max"] + 1, dtype=np.float32)
        sx, sy = frame.shape[1] / size[0], frame.shape[0] / size[1]
        for stride, cls_name, reg_name in zip(self.out["strides"], self.out["class_outputs"], self.out["box_outputs"]):
            cls = outputs[cls_name].reshape(-1, self.out["num_classes"])[:, self.out["person_class"]]
            reg = outputs[reg_name].reshape(-1, 4, self.out["reg_max"] + 1)
            cols = size[0] // stride
            for i in np.nonzero(cls >= self.score_threshold)[0]:
                d = np.exp(reg[i] - reg[i].max(axis=1, keepdims=True))
                ltrb = (d / d.sum(axis=1, keepdims=True) @ bins) * stride
                cx, cy = (i % cols + 0.5) * stride, (i // cols + 0.5) * stride
                x0, y0, x1, y1 = cx - ltrb[0], cy - ltrb[1], cx + ltrb[2], cy + ltrb[3]
                boxes.append([x0 * sx, y0 * sy, (x1 - x0) * sx, (y1 - y0) * sy])
                scores.append(float(cls[i]))
        keep = cv2.dnn.NMSBoxes(boxes, scores, self.score_threshold, self.nms_threshold) if boxes else []
        return [(boxes[i], scores[i]) for i in np.array(keep).flatten()]


def load_net(sidecar_path, build, *required):
    """(eval-mode net, sidecar, weights description) of the net the sidecar describes."""
    sidecar = read_sidecar(sidecar_path, "input", "architecture", *required)
    try:
        model = build(sidecar).eval()
    except (TypeError, ValueError, KeyError) as err:
        fail("model sidecar %s: cannot build the net from its \"architecture\": %s" % (sidecar_path, err))
    checkpoint = (sidecar.get("training") or {}).get("checkpoint")
    if checkpoint and os.path.exists(checkpoint):
        try:
            state = torch.load(checkpoint, map_location="cpu")
            model.load_state_dict(state.get("model", state))
        except Exception as err:  # a truncated file or another net's weights: say which
            fail("checkpoint %s (named by %s) does not fit: %s" % (checkpoint, sidecar_path, err))
        return model, sidecar, "checkpoint " + checkpoint
    return model, sidecar, "random (checkpoint %s not here)" % checkpoint


def to_tensor(image, inp):
    if inp["color_order"] == "RGB":
        image = image[:, :, ::-1]
    x = (image.astype(np.float32) * inp["scale"] - np.array(inp["mean"], np.float32)) / np.array(inp["std"], np.float32)
    return torch.from_numpy(np.ascontiguousarray(x.transpose(2, 0, 1)))[None]


class HandStage:
    """Locator on the person crop -> hand crop of the frame around its heat map's peak -> classifier."""

    def __init__(self, models_dir):
        self.locator, loc, loc_weights = load_net(os.path.join(models_dir, "hand_locator.json"),
                                                  lambda s: build_hand_locator(**s["architecture"]), "output.grid")
        self.classifier, cls, cls_weights = load_net(
            os.path.join(models_dir, "hand_classifier.json"), lambda s: build_hand_classifier(**s["architecture"]),
            "hand_crop.side_over_box_height", "hand_crop.centre")
        self.weights = {"hand_locator": loc_weights, "hand_classifier": cls_weights}
        self.loc_input, self.cls_input = loc["input"], cls["input"]
        self.a = (loc.get("crop") or {}).get("a", 6.5)
        self.grid = loc["output"]["grid"]
        self.side = cls["hand_crop"]["side_over_box_height"]
        # The hand's centre: the arg-max cell, or the heat-weighted mean of the cells around it.
        try:
            self.window_radius = window_radius_of(cls["hand_crop"])
            self.mirror_average = mirror_average_of(cls["hand_crop"])
        except ValueError as err:
            fail("model sidecar %s: %s" % (os.path.join(models_dir, "hand_classifier.json"), err))

    def crop(self, frame, box):
        return crop_person(frame, box, self.loc_input["width"], self.loc_input["height"], self.a)

    def locate(self, frame, box, person):
        """(hand crop ready for the classifier, locator features) of the person crop `person` of `box`."""
        # The classifier sidecar's reading: the crop alone, or the mean with its mirror image (a batch of two).
        heatmap, _, features = run_locator(self.locator, to_tensor(person, self.loc_input), self.mirror_average)
        centre = heat_peak_point(heatmap[0], crop_rect(box, frame.shape[1], frame.shape[0], self.a), self.grid,
                                 self.window_radius)
        hand = crop_hand(frame, hand_rect(centre, box[3], self.side), self.cls_input["width"])
        return hand, features

    def classify(self, hand, features):
        return torch.softmax(self.classifier(to_tensor(hand, self.cls_input), features), dim=1)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", default=os.path.join(ROOT, "models"))
    parser.add_argument("--source", required=True)
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--hqnet-max-diagonal", type=float, default=230.0)
    args = parser.parse_args()
    if args.frames < 1 or args.warmup < 0 or args.threads < 1:
        fail("--frames and --threads must be >= 1 and --warmup >= 0, got %d, %d, %d" % (args.frames, args.threads, args.warmup))
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(args.threads)

    detector = Detector(os.path.join(args.models, "person_detector.onnx"))
    hand = hqnet = classifier = None
    hand_sidecars = [os.path.join(args.models, n + ".json") for n in ("hand_locator", "hand_classifier")]
    weights = {}
    if any(os.path.exists(p) for p in hand_sidecars):
        missing = [p for p in hand_sidecars if not os.path.exists(p)]
        if missing:
            fail("the hand stage needs both hand_locator.json and hand_classifier.json; %s is missing" % missing[0])
        hand = HandStage(args.models)
        weights = hand.weights
    else:
        if os.path.exists(os.path.join(args.models, "hqnet.json")):
            hqnet, hq_sidecar, weights["hqnet"] = load_net(
                os.path.join(args.models, "hqnet.json"), lambda s: net_models.build_hqnet(**s["architecture"]))
        if os.path.exists(os.path.join(args.models, "gvit.json")):
            classifier, cls_sidecar, weights["gvit"] = load_net(
                os.path.join(args.models, "gvit.json"),
                lambda s: net_models.build_classifier(s["model"], **s["architecture"]))
    for net, description in weights.items():
        print("reference %s weights: %s" % (net, description))
    frames = load_frames(args.source, args.frames)
    stage_names = ("decode", "detect", "crop") + (("hand_loc", "hand_cls") if hand else ("hqnet", "gvit")) + ("total",)
    times = {k: [] for k in stage_names}
    with_person = [0]

    def run(encoded, record):
        # Each stage's time is kept only for the frames it ran on, as urgr_bench does.
        t = {}
        t0 = time.perf_counter()
        frame = cv2.imdecode(encoded, cv2.IMREAD_COLOR)
        t["decode"] = time.perf_counter()
        people = detector(frame)
        t["detect"] = time.perf_counter()
        with torch.no_grad():
            if people and hand is not None:
                box, _ = max(people, key=lambda p: p[1])
                person = hand.crop(frame, box)
                t["crop"] = time.perf_counter()
                hand_crop, features = hand.locate(frame, box, person)
                t["hand_loc"] = time.perf_counter()
                hand.classify(hand_crop, features)
                t["hand_cls"] = time.perf_counter()
            elif people and (hqnet is not None or classifier is not None):
                box, _ = max(people, key=lambda p: p[1])
                size = (hq_sidecar if hqnet is not None else cls_sidecar)["input"]["width"]
                a = ((cls_sidecar if classifier is not None else hq_sidecar).get("crop") or {}).get("a", 6.5)
                user = crop_person(frame, box, size, size, a)
                t["crop"] = time.perf_counter()
                if hqnet is not None and math.hypot(box[2], box[3]) < args.hqnet_max_diagonal:
                    grey = cv2.GaussianBlur(cv2.cvtColor(user, cv2.COLOR_BGR2GRAY), (0, 0), 1.4)
                    edges = torch.from_numpy(cv2.Canny(grey, 25.5, 76.5).astype(np.float32) / 255.0)[None, None]
                    restored = hqnet(to_tensor(user, hq_sidecar["input"]), edges)
                    restored = restored[0] if isinstance(restored, (tuple, list)) else restored
                    out = hq_sidecar["output"]
                    pixels = (restored[0].numpy().transpose(1, 2, 0) * np.array(out["std"]) + np.array(out["mean"])) / out["scale"]
                    user = np.clip(np.rint(pixels), 0, 255).astype(np.uint8)
                    t["hqnet"] = time.perf_counter()
                if classifier is not None:
                    size = cls_sidecar["input"]["width"]
                    torch.softmax(classifier(to_tensor(cv2.resize(user, (size, size)), cls_sidecar["input"])), dim=1)
                    t["gvit"] = time.perf_counter()
        if record:
            with_person[0] += bool(people)
            previous = t0
            for name in stage_names[:-1]:
                if name in t:
                    times[name].append(t[name] - previous)
                    previous = t[name]
            times["total"].append(time.perf_counter() - t0)

    for i in range(args.warmup):
        run(frames[i % len(frames)], False)
    start = time.perf_counter()
    for i in range(args.frames):
        run(frames[i % len(frames)], True)
    fps = args.frames / (time.perf_counter() - start)

    def summary(v):
        ordered = sorted(v)
        return {"median_ms": 1000 * statistics.median(v), "p95_ms": 1000 * ordered[min(len(v) - 1, int(0.95 * len(v)))],
                "count": len(v)}

    result = {"pipeline": "reference (cv2.dnn detector, PyTorch eager nets, Python image handling)",
              "frames": args.frames, "threads": args.threads, "fps": fps, "frames_with_person": with_person[0],
              "weights": weights, "stages": {k: summary(v) for k, v in times.items() if v}}
    for k, v in result["stages"].items():
        print("reference %-8s median %7.2f ms  p95 %7.2f ms  (%d frames)" % (k, v["median_ms"], v["p95_ms"], v["count"]))
    print(json.dumps(result))


if __name__ == "__main__":
    main()
