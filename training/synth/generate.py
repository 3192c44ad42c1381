#!/usr/bin/python3
"""Generate a synthetic ultra-range gesture dataset in the urgr dataset format.

  /usr/bin/python3 -m training.synth.generate --out DIR --count N --seed S --split train --workers 2

Writes DIR/images/<split>_<S>_<index>.jpg (640x480, JPEG q95), DIR/hr/<same>.jpg (the zoomed pair,
--hr-size square, JPEG q95) and appends one JSON line per sample to DIR/labels.jsonl.  Every file is
written to a temporary name and renamed; a label line is appended only after its images exist, so an
interrupted run resumes where it stopped (samples whose label is present are skipped). One
generator writes to a folder at a time: a second is refused while the first holds DIR/.generate.lock.
"""
import argparse
import contextlib
import fcntl
import json
import multiprocessing as mp
import os
import sys
import time

import cv2
import numpy as np

from training.synth import scene
from training.synth.backgrounds import SPLITS

_SPLIT_INDEX = {s: i for i, s in enumerate(SPLITS)}
_RETRIES = 8


def sample_seed(base_seed, split, index, attempt=0):
    """The per-sample seed: a hash of (base seed, split, index, attempt), so splits never share seeds."""
    ss = np.random.SeedSequence([int(base_seed), _SPLIT_INDEX[split], int(index), int(attempt)])
    return int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))


def sample_name(split, base_seed, index):
    return "%s_%d_%07d.jpg" % (split, base_seed, index)


def _write_atomic(path, rgb, quality=95):
    ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(rgb[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise RuntimeError("JPEG encoding failed for %s" % path)
    tmp = path + ".tmp%d" % os.getpid()
    with open(tmp, "wb") as f:
        f.write(buf.tobytes())
    os.replace(tmp, path)


def render_with_retries(base_seed, split, index, opts):
    last = None
    for attempt in range(_RETRIES):
        seed = sample_seed(base_seed, split, index, attempt)
        try:
            return scene.render_sample(seed, split, opts)
        except RuntimeError as e:  # e.g. the sampled person fell outside the frame
            last = e
    raise RuntimeError("sample %d: %d attempts failed, last: %s" % (index, _RETRIES, last))


_G = {}


def _init_worker(out, base_seed, split, opts):
    cv2.setNumThreads(1)
    _G.update(out=out, base_seed=base_seed, split=split, opts=opts)


def _work(index):
    out, base_seed, split, opts = _G["out"], _G["base_seed"], _G["split"], _G["opts"]
    name = sample_name(split, base_seed, index)
    try:
        s = render_with_retries(base_seed, split, index, opts)
    except RuntimeError as e:
        return index, None, str(e)
    _write_atomic(os.path.join(out, "images", name), s["image"])
    label = dict(s["label"])
    label["image"] = "images/" + name
    label["index"] = index
    if s["hr_image"] is not None:
        _write_atomic(os.path.join(out, "hr", name), s["hr_image"])
        label["hr_image"] = "hr/" + name
    return index, label, None


def read_done(labels_path):
    """Image paths already labelled; a torn last line (interrupted write) is cut off."""
    done = set()
    if not os.path.exists(labels_path):
        return done
    with open(labels_path, "rb") as f:
        data = f.read()
    good = data.rfind(b"\n") + 1
    if good != len(data):
        with open(labels_path, "r+b") as f:
            f.truncate(good)
    for line in data[:good].splitlines():
        if line.strip():
            done.add(json.loads(line)["image"])
    return done


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="dataset folder (created; resumed if it has labels)")
    p.add_argument("--count", type=int, required=True, help="samples for this split and seed")
    p.add_argument("--seed", type=int, default=0, help="base seed (per-sample seeds derive from it)")
    p.add_argument("--split", choices=SPLITS, default="train")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--distance-min", type=float, default=2.0)
    p.add_argument("--distance-max", type=float, default=28.0)
    p.add_argument("--hr-size", type=int, default=256, help="side of the zoomed pair image; 0 = none")
    p.add_argument("--gesture", default=None, help="only this gesture (default: uniform over all six)")
    p.add_argument("--arm", choices=["left", "right"], default=None, help="only this arm (default: either)")
    p.add_argument("--edge-case", action="append", default=[], choices=scene.EDGE_CASES,
                   help="force this edge case on every sample (repeatable)")
    p.add_argument("--no-edge-cases", action="store_true", help="no randomly mixed-in edge cases")
    p.add_argument("--edge-p", action="append", default=[], metavar="NAME=P",
                   help="probability of a mixed-in edge case (default: %s)" %
                   ", ".join("%s=%g" % kv for kv in scene.DEFAULT_EDGE_P.items()))
    p.add_argument("--photo-fraction", type=float, default=0.55,
                   help="share of samples on photo backdrops (the rest procedural rooms/grounds)")
    p.add_argument("--clutter-fraction", type=float, default=scene.bgs.CLUTTER_FRACTION,
                   help="train split: share of procedural scenes with a clutter texture (a far billboard "
                        "outdoors, murals indoors; 0, the default, renders no clutter)")
    p.add_argument("--figure", type=int, choices=scene.FIGURES, default=scene.FIGURE_LATEST,
                   help="the figure's version: 1 renders the splits the shipped models were trained and measured "
                        "on; 2 adds the figure's ambient occlusion, cloth standing off the limbs and other "
                        "arm placements for 35 %% of the gestures; 3 (the default) adds the webcam's auto-exposure and "
                        "feet only on the photos' standable ground")
    a = p.parse_args(argv)
    if a.count < 0:
        p.error("--count must be >= 0, got %d" % a.count)
    if a.workers < 1:
        p.error("--workers must be >= 1, got %d" % a.workers)
    if not 0.0 <= a.clutter_fraction <= 1.0:
        p.error("--clutter-fraction must be in [0, 1], got %g" % a.clutter_fraction)
    if not 0.0 <= a.photo_fraction <= 1.0:
        p.error("--photo-fraction must be in [0, 1], got %g" % a.photo_fraction)
    edge_p = {k: 0.0 for k in scene.EDGE_CASES} if a.no_edge_cases else dict(scene.DEFAULT_EDGE_P)
    for kv in a.edge_p:
        k, _, v = kv.partition("=")
        if k not in scene.EDGE_CASES:
            p.error("--edge-p: unknown edge case %r (known: %s)" % (k, ", ".join(scene.EDGE_CASES)))
        try:
            edge_p[k] = float(v)
        except ValueError:
            p.error("--edge-p %s: %r is not a probability" % (k, v))
        if not 0.0 <= edge_p[k] <= 1.0:
            p.error("--edge-p %s: %g is not in [0, 1]" % (k, edge_p[k]))
    try:
        opts = scene.Options(a.distance_min, a.distance_max, a.hr_size, edge_p, tuple(a.edge_case),
                             a.gesture, a.arm, a.photo_fraction, a.clutter_fraction, a.figure)
    except ValueError as e:
        p.error(str(e))
    return a, opts


@contextlib.contextmanager
def folder_lock(out):
    """Holds DIR/.generate.lock for the run: two generators appending to one labels.jsonl would write
    each record they share twice (the done-set is read once, at the start). The lock goes with the
    process, however it ends."""
    path = os.path.join(out, ".generate.lock")
    with open(path, "a") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            sys.exit("generate: another generator is writing to %s (it holds %s); wait for it to end, or "
                     "use another --out" % (out, path))
        yield


def main(argv=None):
    a, opts = parse_args(sys.argv[1:] if argv is None else argv)
    os.makedirs(os.path.join(a.out, "images"), exist_ok=True)
    os.makedirs(os.path.join(a.out, "hr"), exist_ok=True)
    with folder_lock(a.out):
        return generate(a, opts)


def generate(a, opts):
    """Renders what `a` asks for that the folder lacks (main(), under the folder's lock)."""
    for sub in ("images", "hr"):  # temporaries of writes that an interruption cut short
        folder = os.path.join(a.out, sub)
        for name in os.listdir(folder):
            if ".jpg.tmp" in name:
                os.remove(os.path.join(folder, name))
    labels_path = os.path.join(a.out, "labels.jsonl")
    done = read_done(labels_path)
    todo = [i for i in range(a.count) if "images/" + sample_name(a.split, a.seed, i) not in done]
    skipped = a.count - len(todo)
    runs_path = os.path.join(a.out, "generator.json")
    runs = {}
    if os.path.exists(runs_path):
        try:
            with open(runs_path) as f:
                runs = json.load(f)
        except (OSError, ValueError) as e:
            sys.exit("generate: %s is unreadable (%s); fix or remove it" % (runs_path, e))
    key = "%s/%d" % (a.split, a.seed)
    wanted = opts.describe()
    if key in runs and runs[key]["options"] != wanted:
        # Image names depend only on split, seed and index: resuming with other options would mix two
        # datasets under one name.
        made = runs[key]["options"]
        differ = {k: (made.get(k), wanted.get(k)) for k in sorted(set(made) | set(wanted)) if made.get(k) != wanted.get(k)}
        if "figure" in differ:  # folders made without the option are figure 1
            differ["figure"] = (made.get("figure", 1), wanted.get("figure", 1))
        sys.exit("generate: %s already holds split %s seed %d made with other options (%s); use another "
                 "--out or --seed, or the same options" % (
                     a.out, a.split, a.seed,
                     "; ".join("%s: made %s, asked %s" % (k, json.dumps(m), json.dumps(w)) for k, (m, w) in differ.items())))
    runs[key] = {"generator": "urgr training/synth", "options": wanted, "count": max(a.count, runs.get(key, {}).get("count", 0))}
    tmp = runs_path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(runs, f, indent=1, sort_keys=True)
    os.replace(tmp, runs_path)
    t0 = time.time()
    made = failed = 0
    last_print = 0.0
    with open(labels_path, "a") as labels:
        if a.workers == 1:
            _init_worker(a.out, a.seed, a.split, opts)
            results = map(_work, todo)
            pool = None
        else:
            # spawn, not fork: OpenCV here runs on TBB, and a TBB scheduler copied by fork can deadlock
            # the child (the CI run hung here once the parent had rendered in-process).
            pool = mp.get_context("spawn").Pool(a.workers, _init_worker, (a.out, a.seed, a.split, opts))
            results = pool.imap_unordered(_work, todo, chunksize=2)
        try:
            for index, label, err in results:
                if label is None:
                    failed += 1
                    sys.stderr.write("\ngenerate: %s\n" % err)
                else:
                    labels.write(json.dumps(label, sort_keys=True) + "\n")
                    labels.flush()
                    made += 1
                now = time.time()
                if now - last_print > 1.0 or made + failed == len(todo):
                    rate = made / max(now - t0, 1e-9)
                    eta = (len(todo) - made - failed) / max(rate, 1e-9)
                    sys.stderr.write("\rgenerate %s: %d/%d done (%d skipped, %d failed), %.2f samples/s, eta %dm%02ds "
                                     % (a.split, skipped + made, a.count, skipped, failed, rate, eta // 60, eta % 60))
                    sys.stderr.flush()
                    last_print = now
        except BaseException:
            if pool is not None:  # interrupted: stop the workers now (finished samples are kept)
                pool.terminate()
                pool.join()
                pool = None
            raise
        finally:
            if pool is not None:
                pool.close()
                pool.join()
    sys.stderr.write("\n")
    elapsed = time.time() - t0
    print(json.dumps({"made": made, "skipped": skipped, "failed": failed, "seconds": round(elapsed, 2),
                      "samples_per_s": round(made / elapsed, 3) if elapsed > 0 and made else None}))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
