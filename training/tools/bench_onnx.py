#!/usr/bin/python3
"""OpenCV DNN latency of ONNX models: median (and p90) of N forwards after warm-up, on random
inputs of the graph's static input shapes, with a fixed number of OpenCV threads. Also the median
process CPU time per forward and the p10/min of the wall times: on a machine shared with other jobs
the median inflates, while min/p10 (runs that got the cores) approach the quiet-machine latency.

  /usr/bin/python3 training/tools/bench_onnx.py models/hqnet.onnx models/gvit.onnx --threads 2
  /usr/bin/python3 training/tools/bench_onnx.py --build gvit --size 96 --set patch=12   # unexported config
Prints one line per model and, with --json, a JSON list.
"""
import argparse
import json
import os
import sys
import tempfile
import time

import cv2
import numpy as np
import onnx

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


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


def bench(path, threads, runs, warmup):
    cv2.setNumThreads(threads)
    net = cv2.dnn.readNetFromONNX(path)
    rng = np.random.default_rng(0)
    feeds = {name: rng.standard_normal(shape).astype(np.float32) for name, shape in input_shapes(path).items()}
    times, cpu_times = [], []
    for i in range(warmup + runs):
        start, start_cpu = time.perf_counter(), time.process_time()
        for name, array in feeds.items():
            net.setInput(array, name)
        net.forward()
        if i >= warmup:
            times.append((time.perf_counter() - start) * 1000.0)
            cpu_times.append((time.process_time() - start_cpu) * 1000.0)
    return {"model": path, "threads": threads, "runs": runs,
            "median_ms": round(float(np.median(times)), 3), "p90_ms": round(float(np.percentile(times, 90)), 3),
            "min_ms": round(float(np.min(times)), 3), "p10_ms": round(float(np.percentile(times, 10)), 3),
            "median_cpu_ms": round(float(np.median(cpu_times)), 3), "load_average_1min": os.getloadavg()[0],
            "inputs": {k: v for k, v in input_shapes(path).items()}}


def export_built(kind, size, overrides):
    import torch
    from urgr_train import export as exporter
    from urgr_train.models import build_classifier, build_hqnet
    config = {"image_size": size}
    for item in overrides:
        key, _, value = item.partition("=")
        config[key] = json.loads(value) if value[:1] in "[{0123456789-" or value in ("true", "false") else value
    torch.manual_seed(0)
    model = build_hqnet(**config) if kind == "hqnet" else build_classifier(kind, **config)
    path = os.path.join(tempfile.mkdtemp(prefix="urgr_bench_"), f"{kind}.onnx")
    exporter.export_model(model.eval(), "hqnet" if kind == "hqnet" else "classifier", size, path)
    return path


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("onnx", nargs="*", help="ONNX files to time")
    parser.add_argument("--build", choices=["hqnet", "gvit", "vit", "gcn", "cnn", "densenet"],
                        help="build, export (untrained) and time this model instead of a file")
    parser.add_argument("--size", type=int, default=96, help="input size for --build")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="model config override for --build, e.g. patch=12 or gcn_channels=[8,16]")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--json", action="store_true", help="also print the results as one JSON list")
    args = parser.parse_args()
    paths = list(args.onnx)
    if args.build:
        paths.append(export_built(args.build, args.size, args.set))
    if not paths:
        parser.error("give ONNX files or --build")
    results = []
    for path in paths:
        if not os.path.isfile(path):
            raise SystemExit(f"bench_onnx: no such model file: {path}")
        result = bench(path, args.threads, args.runs, args.warmup)
        results.append(result)
        label = f"{args.build} size {args.size} {' '.join(args.set)}" if args.build and path == paths[-1] else path
        print(f"{label}: median {result['median_ms']} ms, p90 {result['p90_ms']} ms, p10 {result['p10_ms']} ms, "
              f"min {result['min_ms']} ms, CPU time "
              f"{result['median_cpu_ms']} ms ({args.threads} threads, {args.runs} runs, "
              f"load {result['load_average_1min']:.1f})")
    if args.json:
        print(json.dumps(results))


if __name__ == "__main__":
    main()
