#!/usr/bin/python3
"""OpenCV DNN latency of ONNX models on random inputs of each graph's static input shapes, with a
fixed number of OpenCV threads. Several models are timed round-robin in one process, so that on a
machine shared with other jobs they all see the same load; report min, p10 and median per model.
On a busy machine the median inflates while min/p10 (runs that got the cores) stay close to the
quiet-machine latency; `load` is the 1-minute load average during the run.

  /usr/bin/python3 -m training.tools.bench_onnx models/hqnet.onnx models/gvit.onnx --threads 2
  /usr/bin/python3 -m training.tools.bench_onnx --config gvit --config gvit:image_size=64,patch=8 \
      --config hqnet --config "hqnet:width=16"      # untrained models of these configs (defaults + overrides)
"""
import argparse
import json
import os
import tempfile
import time

import cv2
import numpy as np
import onnx



def input_shapes(path):
    graph = onnx.load(path).graph
    initialisers = {i.name for i in graph.initializer}
    shapes = {}
    for value in graph.input:
        if value.name in initialisers:
            continue
        dims = [d.dim_value for d in value.type.tensor_type.shape.dim]
        if any(d <= 0 for d in dims):
            raise SystemExit(f"{path}: input {value.name!r} has a dynamic shape {dims}; urgr exports static shapes")
        shapes[value.name] = dims
    return shapes


def parse_config(spec):
    """'gvit:image_size=64,patch=8' -> ('gvit', {...}) on top of the training defaults."""
    from training.urgr_train.models import CLASSIFIER_NAMES, DEFAULT_GVIT, DEFAULT_HQNET
    kind, _, overrides = spec.partition(":")
    if kind != "hqnet" and kind not in CLASSIFIER_NAMES:
        raise SystemExit(f"--config {spec!r}: model must be hqnet or one of {CLASSIFIER_NAMES}")
    config = dict(DEFAULT_HQNET if kind == "hqnet" else DEFAULT_GVIT if kind == "gvit" else {"image_size": 96})
    items, depth, current = [], 0, ""
    for ch in overrides:  # split on commas outside [...] so lists like gcn_channels=[8,16] survive
        depth += {"[": 1, "]": -1}.get(ch, 0)
        if ch == "," and depth == 0:
            items.append(current)
            current = ""
        else:
            current += ch
    items.append(current)
    for item in filter(None, items):
        key, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"--config {spec!r}: expected key=value, got {item!r}")
        try:
            config[key] = json.loads(value)
        except json.JSONDecodeError:
            config[key] = value
    return kind, config


def export_config(kind, config, folder):
    import torch
    from training.urgr_train.export import export_model
    from training.urgr_train.models import build_classifier, build_hqnet
    torch.manual_seed(0)
    model = build_hqnet(**config) if kind == "hqnet" else build_classifier(kind, **config)
    path = os.path.join(folder, f"{kind}_{len(os.listdir(folder))}.onnx")
    export_model(model.eval(), "hqnet" if kind == "hqnet" else "classifier", config["image_size"], path)
    return path


def bench(entries, threads, runs, warmup):
    cv2.setNumThreads(threads)
    rng = np.random.default_rng(0)
    nets = []
    for label, path in entries:
        net = cv2.dnn.readNetFromONNX(path)
        feeds = {name: rng.standard_normal(shape).astype(np.float32) for name, shape in input_shapes(path).items()}
        nets.append((label, path, net, feeds, []))
    loads = []
    for i in range(warmup + runs):
        for _, _, net, feeds, times in nets:
            start = time.perf_counter()
            for name, array in feeds.items():
                net.setInput(array, name)
            net.forward()
            if i >= warmup:
                times.append((time.perf_counter() - start) * 1000.0)
        loads.append(os.getloadavg()[0])
    return [{"model": label, "onnx": path, "threads": threads, "runs": runs,
             "min_ms": round(float(np.min(t)), 3), "p10_ms": round(float(np.percentile(t, 10)), 3),
             "median_ms": round(float(np.median(t)), 3), "p90_ms": round(float(np.percentile(t, 90)), 3),
             "load_average_1min": round(float(np.mean(loads)), 2)} for label, path, _, _, t in nets]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("onnx", nargs="*", help="ONNX files to time")
    parser.add_argument("--config", action="append", default=[], metavar="MODEL[:key=value,...]",
                        help="also build, export (untrained) and time this configuration")
    parser.add_argument("--threads", type=int, default=2, help="cv::setNumThreads")
    parser.add_argument("--runs", type=int, default=40)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--json", action="store_true", help="also print the results as one JSON list")
    args = parser.parse_args()
    entries = []
    for path in args.onnx:
        if not os.path.isfile(path):
            raise SystemExit(f"bench_onnx: no such model file: {path}")
        entries.append((path, path))
    if not entries and not args.config:
        parser.error("give ONNX files and/or --config")
    with tempfile.TemporaryDirectory(prefix="urgr_bench_") as folder:
        for spec in args.config:
            kind, config = parse_config(spec)
            entries.append((spec, export_config(kind, config, folder)))
        results = bench(entries, args.threads, args.runs, args.warmup)
    width = max(len(r["model"]) for r in results)
    print(f"OpenCV {cv2.__version__}, {args.threads} thread(s), {args.runs} runs each, round-robin, "
          f"load average {results[0]['load_average_1min']}")
    for r in results:
        print(f"{r['model']:<{width}}  min {r['min_ms']:7.2f}  p10 {r['p10_ms']:7.2f}  median {r['median_ms']:7.2f}"
              f"  p90 {r['p90_ms']:7.2f} ms")
    if args.json:
        print(json.dumps(results))


if __name__ == "__main__":
    main()
