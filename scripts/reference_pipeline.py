#!/usr/bin/python3
"""The reference pipeline of issue 8: the same models run the way the paper authors' public Python
code runs them -- the detector through cv2.dnn with decoding in numpy, the crop and image handling in
Python, HQ-Net and the classifier in PyTorch eager -- over the same frames as urgr_bench, so that
the speed ratio compares implementations, not models.

  /usr/bin/python3 scripts/reference_pipeline.py [--models DIR] [--source DIR_OR_VIDEO] [--frames N]

Prints per-stage medians and, last, one JSON line with "fps". HQ-Net and the classifier are rebuilt
from their sidecars' "architecture" block; weights come from the checkpoint the sidecar names
("training.checkpoint") when it exists, else they are random -- the timing is the same either way.
"""
import argparse
import glob
import json
import math
import os
import statistics
import sys
import time

import cv2
import numpy as np
import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "training"))
from urgr_train import models as net_models  # noqa: E402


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
        raise SystemExit("reference_pipeline: --source is required")
    if not frames:
        raise SystemExit("reference_pipeline: no frames in %s" % source)
    return [cv2.imencode(".jpg", f)[1] for f in frames]


class Detector:
    def __init__(self, onnx_path, score_threshold=0.35, nms_threshold=0.5):
        with open(os.path.splitext(onnx_path)[0] + ".json") as f:
            self.sidecar = json.load(f)
        self.net = cv2.dnn.readNetFromONNX(onnx_path)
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


def crop(frame, box, a, size):
    x, y, w, h = box
    margin = math.hypot(w, h) / a
    x0, y0 = max(0, math.floor(x - margin)), max(0, math.floor(y - margin))
    x1, y1 = min(frame.shape[1], math.ceil(x + w + margin)), min(frame.shape[0], math.ceil(y + h + margin))
    return cv2.resize(frame[y0:y1, x0:x1], (size, size))


def load_net(sidecar_path, build):
    with open(sidecar_path) as f:
        sidecar = json.load(f)
    model = build(sidecar).eval()
    checkpoint = (sidecar.get("training") or {}).get("checkpoint")
    if checkpoint and os.path.exists(checkpoint):
        state = torch.load(checkpoint, map_location="cpu")
        model.load_state_dict(state.get("model", state))
    return model, sidecar


def to_tensor(image, inp):
    if inp["color_order"] == "RGB":
        image = image[:, :, ::-1]
    x = (image.astype(np.float32) * inp["scale"] - np.array(inp["mean"], np.float32)) / np.array(inp["std"], np.float32)
    return torch.from_numpy(np.ascontiguousarray(x.transpose(2, 0, 1)))[None]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", default=os.path.join(ROOT, "models"))
    parser.add_argument("--source", required=True)
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--hqnet-max-diagonal", type=float, default=230.0)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(args.threads)

    detector = Detector(os.path.join(args.models, "person_detector.onnx"))
    hqnet = classifier = None
    if os.path.exists(os.path.join(args.models, "hqnet.json")):
        hqnet, hq_sidecar = load_net(os.path.join(args.models, "hqnet.json"),
                                     lambda s: net_models.build_hqnet(**s["architecture"]))
    if os.path.exists(os.path.join(args.models, "gvit.json")):
        classifier, cls_sidecar = load_net(os.path.join(args.models, "gvit.json"),
                                           lambda s: net_models.build_classifier(s["model"], **s["architecture"]))
    frames = load_frames(args.source, args.frames)
    times = {k: [] for k in ("decode", "detect", "crop", "hqnet", "gvit", "total")}

    def run(encoded, record):
        t0 = time.perf_counter()
        frame = cv2.imdecode(encoded, cv2.IMREAD_COLOR)
        t1 = time.perf_counter()
        people = detector(frame)
        t2 = time.perf_counter()
        th = tg = t3 = t2
        if people and (hqnet is not None or classifier is not None):
            box, _ = max(people, key=lambda p: p[1])
            size = (hq_sidecar if hqnet is not None else cls_sidecar)["input"]["width"]
            a = (cls_sidecar if classifier is not None else hq_sidecar).get("crop", {}).get("a", 6.5)
            user = crop(frame, box, a, size)
            t3 = th = time.perf_counter()
            with torch.no_grad():
                if hqnet is not None and math.hypot(box[2], box[3]) < args.hqnet_max_diagonal:
                    grey = cv2.GaussianBlur(cv2.cvtColor(user, cv2.COLOR_BGR2GRAY), (0, 0), 1.4)
                    edges = torch.from_numpy(cv2.Canny(grey, 25.5, 76.5).astype(np.float32) / 255.0)[None, None]
                    restored = hqnet(to_tensor(user, hq_sidecar["input"]), edges)
                    restored = restored[0] if isinstance(restored, (tuple, list)) else restored
                    out = hq_sidecar["output"]
                    pixels = (restored[0].numpy().transpose(1, 2, 0) * np.array(out["std"]) + np.array(out["mean"])) / out["scale"]
                    user = np.clip(np.rint(pixels), 0, 255).astype(np.uint8)
                th = time.perf_counter()
                if classifier is not None:
                    size = cls_sidecar["input"]["width"]
                    torch.softmax(classifier(to_tensor(cv2.resize(user, (size, size)), cls_sidecar["input"])), dim=1)
                tg = time.perf_counter()
        if record:
            times["decode"].append(t1 - t0)
            times["detect"].append(t2 - t1)
            times["crop"].append(t3 - t2)
            times["hqnet"].append(th - t3)
            times["gvit"].append(tg - th)
            times["total"].append(time.perf_counter() - t0)

    for i in range(args.warmup):
        run(frames[i % len(frames)], False)
    start = time.perf_counter()
    for i in range(args.frames):
        run(frames[i % len(frames)], True)
    fps = args.frames / (time.perf_counter() - start)
    result = {"pipeline": "reference (cv2.dnn detector, PyTorch eager nets, Python image handling)",
              "frames": args.frames, "threads": args.threads, "fps": fps,
              "stages": {k: {"median_ms": 1000 * statistics.median(v)} for k, v in times.items() if v}}
    for k, v in result["stages"].items():
        print("reference %-7s median %7.2f ms" % (k, v["median_ms"]))
    print(json.dumps(result))


if __name__ == "__main__":
    main()
