#!/usr/bin/python3
"""Training speed of train_gvit.py / train_hqnet.py under the CPU settings that were measured to
matter (training/README.md, 'Speed on a CPU'): each configuration trains --steps optimiser steps on
DATA (its 'train' split; 'val' validates once at the end, not timed) and the seconds per step between
the first and the last log row are reported, with samples/s and the projected hours per 50k samples.

  /usr/bin/python3 -m training.tools.bench_train_speed --data DATA --cache CACHE \
      --hqnet-checkpoint runs/hqnet/best.pt [--steps 40] [--only final,baseline]

Configurations (cumulative, in order): baseline = the settings before the speed work (reference BLAS
through LD_LIBRARY_PATH, torch's default threads, glibc releasing memory, image files, 2 workers);
keep-memory; threads-1; openblas; cache; cache-workers-0; memo (GViT: --sr-memo-draws 2). Without
--hqnet-checkpoint, GViT runs with --sr-model none and the memo row is skipped.
"""
import argparse
import csv
import os
import subprocess
import sys
import tempfile

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PY = "/usr/bin/python3"
REFERENCE_BLAS_DIR = "/usr/lib/x86_64-linux-gnu/blas"
STEPS = ["baseline", "keep-memory", "threads-1", "openblas", "cache", "cache-workers-0", "memo"]


def configuration(name, args):
    """(extra flags, extra environment) of the cumulative configuration `name`."""
    upto = STEPS.index(name)
    flags, env = [], {}
    flags += ["--release-memory"] if upto < STEPS.index("keep-memory") else []
    flags += ["--threads", "0"] if upto < STEPS.index("threads-1") else ["--threads", "1"]
    if upto < STEPS.index("openblas"):
        env["LD_LIBRARY_PATH"] = REFERENCE_BLAS_DIR
    if upto >= STEPS.index("cache"):
        flags += ["--cache", args.cache]
    flags += ["--workers", "0" if upto >= STEPS.index("cache-workers-0") else "2"]
    if name == "memo":
        flags += ["--sr-memo-draws", "2"]
    return flags, env


def seconds_per_step(log_path):
    with open(log_path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["phase"] == "train"]
    if len(rows) < 2:
        raise SystemExit(f"{log_path}: fewer than two train rows; raise --steps")
    first, last = rows[0], rows[-1]
    return (float(last["elapsed_s"]) - float(first["elapsed_s"])) / (int(last["step"]) - int(first["step"]))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True, help="dataset with 'train' and 'val' records")
    parser.add_argument("--cache", required=True, help="crop cache folder for the cached configurations")
    parser.add_argument("--hqnet-checkpoint", help="HQ-Net for GViT's SR front (else --sr-model none)")
    parser.add_argument("--task", choices=["gvit", "hqnet"], default="gvit")
    parser.add_argument("--steps", type=int, default=40, help="optimiser steps per configuration")
    parser.add_argument("--batch-size", type=int, default=16)
    parser.add_argument("--only", help="comma-separated configuration names (default: all)")
    args = parser.parse_args()
    names = args.only.split(",") if args.only else list(STEPS)
    for name in names:
        if name not in STEPS:
            parser.error(f"unknown configuration {name!r}; choose from {', '.join(STEPS)}")
    if "memo" in names and (args.task != "gvit" or not args.hqnet_checkpoint):
        names.remove("memo")
    log_every = max(1, args.steps // 4)
    print(f"{'configuration':18s} {'s/step':>7s} {'steps/s':>8s} {'samples/s':>9s} {'h per 50k':>9s}", flush=True)
    with tempfile.TemporaryDirectory(prefix="urgr_bench_train_") as work:
        for name in names:
            flags, env = configuration(name, args)
            out = os.path.join(work, name)
            cmd = [PY, "-m", f"training.train_{args.task}", "--data", args.data, "--out", out,
                   "--epochs", "1", "--max-steps", str(args.steps), "--log-every", str(log_every),
                   "--batch-size", str(args.batch_size), "--no-progress", *flags]
            if args.task == "gvit" and args.hqnet_checkpoint:
                cmd += ["--sr-model", "hqnet", "--hqnet-checkpoint", args.hqnet_checkpoint]
            result = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "PYTHONPATH": REPO, **env})
            if result.returncode != 0:
                print(f"{name}: exit {result.returncode}\n{result.stderr[-2000:]}", file=sys.stderr)
                return 1
            s = seconds_per_step(os.path.join(out, "log.csv"))
            samples = args.batch_size / s
            print(f"{name:18s} {s:7.3f} {1 / s:8.2f} {samples:9.1f} {50000 / samples / 3600:9.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
