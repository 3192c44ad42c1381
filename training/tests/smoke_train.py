#!/usr/bin/python3
"""Smoke test of the whole training pipeline from a clean clone (< 3 min on 2 cores):
tiny generated dataset -> a few steps of train_hqnet.py and train_gvit.py (loss must fall) ->
resume -> GViT on HQ-Net output, online and from the crop cache + SR memo -> the pose cache and GViT
on the pose maps (evaluated) -> evaluate.py (with the cache) -> export_onnx.py (cv2.dnn parity) ->
the exports load and run in cv2.dnn as their sidecars describe -> the shipped hand stage's recipe
(make_default_models.sh ENSEMBLE=1, tiny: both pairs and the quick read's threshold; then INIT_DIR, fine-tuning them) -> a 2-process
DDP run (gloo) through torchrun.

  /usr/bin/python3 training/tests/smoke_train.py [--keep DIR] [--no-ddp]
Exit status 0 on success; on failure the failing step and its output are printed.
"""
import argparse
import csv
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
# The steps run the training package as modules (python3 -m training.NAME): the repository's root
# goes first on their import path, wherever this is started from.
PYTHONPATH = os.pathsep.join([REPO] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])
PY = "/usr/bin/python3"


class SmokeFailure(Exception):
    pass


STEP_TIMEOUT_S = 600  # a hung step (e.g. a DDP rendezvous that never completes) fails instead of blocking CI


def run(step, cmd, env=None):
    started = time.time()
    # Own process group: on a timeout the whole tree goes (torchrun's workers too). Killing only the
    # direct child left grandchildren holding the output pipes, and the wait for them never ended.
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": PYTHONPATH, **(env or {})}, start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=STEP_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        stdout, stderr = proc.communicate()
        raise SmokeFailure(f"{step}: no result after {STEP_TIMEOUT_S} s\n$ {' '.join(cmd)}\n{stdout[-2000:]}\n{stderr[-2000:]}")
    if proc.returncode != 0:
        raise SmokeFailure(f"{step}: exit {proc.returncode}\n$ {' '.join(cmd)}\n{stdout[-3000:]}\n{stderr[-3000:]}")
    print(f"ok   {step} ({time.time() - started:.1f} s)", flush=True)
    return stdout


def free_local_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def train_losses(run_dir):
    with open(os.path.join(run_dir, "log.csv"), newline="") as f:
        return [float(r["loss"]) for r in csv.DictReader(f) if r["phase"] == "train"]


def check_falls(step, losses, fraction):
    if len(losses) < 6:
        raise SmokeFailure(f"{step}: only {len(losses)} train-loss rows in log.csv")
    first, last = np.mean(losses[:3]), np.mean(losses[-3:])
    if not last < fraction * first:
        raise SmokeFailure(f"{step}: loss did not fall enough: first {first:.5f}, last {last:.5f} (need < {fraction} x first)")
    print(f"ok   {step}: loss {first:.5f} -> {last:.5f}", flush=True)


def check_opencv_loads(models_dir, name):
    import cv2
    sidecar = json.load(open(os.path.join(models_dir, f"{name}.json")))
    net = cv2.dnn.readNetFromONNX(os.path.join(models_dir, sidecar["onnx"]))
    w, h = sidecar["input"]["width"], sidecar["input"]["height"]
    net.setInput(np.zeros((1, 3, h, w), np.float32), sidecar["input"]["name"])
    if "preprocess" in sidecar:
        net.setInput(np.zeros((1, 1, h, w), np.float32), sidecar["preprocess"]["canny"]["input"])
    out = net.forward(sidecar["output"]["names"][0])
    if not np.isfinite(out).all():
        raise SmokeFailure(f"{name}: cv2.dnn output is not finite")
    print(f"ok   cv2.dnn loads and runs {name}.onnx -> {tuple(out.shape)}", flush=True)


def check_shipped_hand_recipe(work):
    """training/make_default_models.sh ENSEMBLE=1 at a tiny size: generation, both locators, the fusions,
    the evaluations, the export of both pairs and the quick read's threshold into the manifest."""
    models = os.path.join(work, "hand_models")
    os.makedirs(models)
    shutil.copy(os.path.join(REPO, "models", "recognizer.json"), models)
    sizes = {"TRAIN_COUNT": "36", "VAL_COUNT": "18", "TEST_COUNT": "12", "EPOCHS_LOCATOR": "1", "EPOCHS_HAND": "1",
             "EPOCHS_HAND_LOCATED": "1", "MIN_EXPORT_VAL_ACC": "0", "ENSEMBLE": "1", "EXPORT_DIR": models,
             "FIXTURE_DIR": os.path.join(work, "hand_fixtures"), "OMP_NUM_THREADS": "2"}
    run("make_default_models.sh ENSEMBLE=1 (tiny)",
        ["bash", os.path.join(REPO, "training", "make_default_models.sh"), os.path.join(work, "hand_data"),
         os.path.join(work, "hand_runs")], sizes)
    for folder in (models, os.path.join(models, "single_locator")):
        for name in ("hand_locator", "hand_classifier"):
            if not os.path.isfile(os.path.join(folder, f"{name}.onnx")):
                raise SmokeFailure(f"make_default_models.sh: no {name}.onnx in {folder}")
        check_opencv_loads(folder, "hand_locator")
    for folder in ("hand_fixtures", os.path.join("hand_fixtures", "single_locator")):  # each pair's own
        for name in ("hand_locator", "hand_classifier"):
            if not os.path.isfile(os.path.join(work, folder, f"{name}_parity.json")):
                raise SmokeFailure(f"make_default_models.sh: no {name} parity fixture in {folder}")
    with open(os.path.join(models, "recognizer.json")) as f:
        threshold = json.load(f)["hand_quick_read"]["min_confidence"]
    with open(os.path.join(work, "hand_runs", "quick_read_test.json")) as f:
        table = json.load(f)
    if threshold not in [r["threshold"] for r in table["rows"]] + [1.0]:
        raise SmokeFailure(f"make_default_models.sh: the manifest's quick read threshold {threshold} is not one it chose from")
    print(f"ok   both pairs exported, the quick read's threshold {threshold:g} in the manifest", flush=True)
    # INIT_DIR: the same recipe fine-tuning what it just exported (locator B out of the two-locator file).
    tuned = os.path.join(work, "hand_models_tuned")
    os.makedirs(tuned)
    shutil.copy(os.path.join(REPO, "models", "recognizer.json"), tuned)
    out = run("make_default_models.sh ENSEMBLE=1 INIT_DIR (tiny)",
        ["bash", os.path.join(REPO, "training", "make_default_models.sh"), os.path.join(work, "hand_data"),
         os.path.join(work, "hand_runs_tuned")], dict(sizes, INIT_DIR=models, EXPORT_DIR=tuned))
    starts = out.count(f"initialised from {models}")
    if starts != 3 or "member 1 of" not in out:  # locator A, the hand net, locator B (out of the pair of two)
        raise SmokeFailure(f"INIT_DIR: {starts} of the 3 training steps started from {models}'s exports")
    for folder in (tuned, os.path.join(tuned, "single_locator")):
        for name in ("hand_locator", "hand_classifier"):
            with open(os.path.join(folder, f"{name}.json")) as f:
                description = json.load(f)["training"]["description"]
            if "fine-tuned from" not in description:
                raise SmokeFailure(f"INIT_DIR: {folder}/{name}.json does not say it was fine-tuned: {description!r}")
        check_opencv_loads(folder, "hand_locator")
    print("ok   INIT_DIR fine-tunes the exported pairs and exports them again", flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--keep", help="work in this folder and keep it (default: a temporary folder, removed)")
    parser.add_argument("--no-ddp", action="store_true", help="skip the torchrun DDP step")
    args = parser.parse_args()
    work = args.keep or tempfile.mkdtemp(prefix="urgr_smoke_")
    os.makedirs(work, exist_ok=True)
    started = time.time()
    env = {"OMP_NUM_THREADS": "2"}
    data, models, fixtures, cache = (os.path.join(work, d) for d in ("data", "models", "fixtures", "cache"))
    # 32 px models keep this fast on a busy 2-core machine; export/parity of the default sizes is
    # covered by test_export.py and make_test_models.py --default-architecture.
    common = ["--data", data, "--workers", "0", "--no-progress", "--no-augment", "--log-every", "1",
              "--warmup-steps", "2", "--image-size", "32", "--threads", "2"]
    small_hqnet = ["--width", "4", "--edge-width", "4", "--latent", "8,8,16"]
    try:
        run("tiny dataset", [PY, os.path.join(HERE, "tiny_dataset.py"), data, "--per-class", "6"])
        # Full-batch steps on a fixed, unaugmented set: the loss must fall monotonically-ish.
        hq = os.path.join(work, "hqnet")
        run("train_hqnet.py", [PY, "-m", "training.train_hqnet", *common, *small_hqnet, "--out", hq,
                               "--epochs", "8", "--batch-size", "32", "--lr", "0.005", "--jpeg-min", "20",
                               "--jpeg-max", "20"], env)
        check_falls("HQ-Net loss", train_losses(hq), 0.95)
        gv = os.path.join(work, "gvit")
        gvit_small = ["--patch", "8"]
        run("train_gvit.py", [PY, "-m", "training.train_gvit", *common, *gvit_small, "--out", gv,
                              "--epochs", "10", "--batch-size", "32", "--lr", "0.002"], env)
        check_falls("GViT loss", train_losses(gv), 0.9)
        run("train_gvit.py --resume", [PY, "-m", "training.train_gvit", *common, *gvit_small,
                                       "--out", gv, "--epochs", "11", "--batch-size", "32", "--lr", "0.002",
                                       "--resume", os.path.join(gv, "last.pt")], env)
        if len(train_losses(gv)) != 11:
            raise SmokeFailure(f"resume: expected 11 train rows in log.csv, found {len(train_losses(gv))}")
        run("train_gvit.py --sr-model hqnet", [PY, "-m", "training.train_gvit", *common,
                                               "--out", os.path.join(work, "gvit_sr"), "--max-steps", "2",
                                               "--batch-size", "8", "--sr-model", "hqnet", "--model", "gcn",
                                               "--hqnet-checkpoint", os.path.join(hq, "best.pt")], env)
        run("train_gvit.py --cache --sr-memo-draws 2", [PY, "-m", "training.train_gvit", *common,
                                                        "--out", os.path.join(work, "gvit_memo"), "--max-steps", "3",
                                                        "--batch-size", "8", "--sr-model", "hqnet", "--model", "gcn",
                                                        "--hqnet-checkpoint", os.path.join(hq, "best.pt"),
                                                        "--cache", cache, "--sr-memo-draws", "2"], env)
        if not any(name.startswith("sr-") for d in os.listdir(cache) for name in os.listdir(os.path.join(cache, d))):
            raise SmokeFailure(f"--sr-memo-draws: no SR memo in {cache}")
        # GViT told the pose: the frozen pose net's keypoints cached once, then read as input maps.
        run("cache_pose.py", [PY, "-m", "training.cache_pose", "--data", data], env)
        gv_pose = os.path.join(work, "gvit_pose")
        run("train_gvit.py --pose-maps", [PY, "-m", "training.train_gvit", *common, *gvit_small, "--out", gv_pose,
                                          "--max-steps", "3", "--batch-size", "8", "--pose-maps"], env)
        pose_report = os.path.join(work, "eval_pose.json")
        run("evaluate.py (pose maps)", [PY, "-m", "training.evaluate", "--data", data, "--split", "val",
                                        "--classifier", os.path.join(gv_pose, "best.pt"), "--workers", "0",
                                        "--out-json", pose_report], env)
        if not 0 <= json.load(open(pose_report))["classification"]["accuracy"] <= 1:
            raise SmokeFailure("evaluate.py: the pose-maps classifier's report lacks accuracy")
        report = os.path.join(work, "eval.json")
        run("evaluate.py", [PY, "-m", "training.evaluate", "--data", data, "--split", "val",
                            "--classifier", os.path.join(gv, "best.pt"), "--sr-model", "hqnet",
                            "--hqnet-checkpoint", os.path.join(hq, "best.pt"), "--workers", "0", "--cache", cache,
                            "--out-json", report, "--out-md", os.path.join(work, "eval.md")], env)
        results = json.load(open(report))
        if not 0 <= results["classification"]["accuracy"] <= 1 or "hqnet" not in results["super_resolution"]["pairs"]["all"]:
            raise SmokeFailure("evaluate.py: report lacks accuracy or HQ-Net PSNR")
        for ckpt, name in ((os.path.join(hq, "best.pt"), "hqnet"), (os.path.join(gv, "best.pt"), "gvit")):
            run(f"export_onnx.py {name}", [PY, "-m", "training.export_onnx", "--checkpoint", ckpt,
                                           "--name", name, "--out-dir", models, "--fixture-dir", fixtures,
                                           "--allow-uniform-attention", "--metrics", report])
            check_opencv_loads(models, name)
        check_shipped_hand_recipe(work)
        if not args.no_ddp:
            torchrun = shutil.which("torchrun")
            if torchrun is None:
                raise SmokeFailure("torchrun not found (python3-torch ships it); use --no-ddp to skip")
            # --redirects/--tee 1: Debian's torch 1.13 on Python 3.11 crashes on the default value 0.
            run("torchrun DDP (2 processes, gloo)",
                [torchrun, "--nnodes=1", "--nproc_per_node=2", "--master_addr=127.0.0.1",
                 f"--master_port={free_local_port()}", "--redirects", "1", "--tee", "1",
                 "--log_dir", os.path.join(work, "torchrun_logs"), "-m", "training.train_gvit",
                 *common[:-2], "--threads", "1", "--out", os.path.join(work, "gvit_ddp"), "--max-steps", "2",
                 "--batch-size", "8", "--model", "vit", "--patch", "8"],
                # Static rendezvous on 127.0.0.1, not --standalone: that one hands the workers this
                # host's name as the master address, and in a chroot or container the name need not
                # resolve (the workers then retried until the step's timeout). gloo too: loopback.
                {"OMP_NUM_THREADS": "1", "GLOO_SOCKET_IFNAME": "lo"})
    except SmokeFailure as failure:
        print(f"FAIL {failure}", file=sys.stderr)
        return 1
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    print(f"smoke_train: all steps passed in {time.time() - started:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
