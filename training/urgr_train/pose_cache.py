"""The frozen body-pose net's keypoints, computed once per record and kept beside the dataset, so a
classifier that reads the pose trains without running the pose net every epoch.

The pose is the runtime's: the shipped MoveNet (models/pose_estimator.onnx) on the record's labelled
person box, the square crop rule and decode of scripts/validate_tfjs.py (which the C++ matches). The
cache is one .npz per pose model and crop, named by the model's sha256 and crop scale, in
`<data>/pose_cache/`:
  images [N] (the records' image paths), keypoints [N, K, 3] (x, y in frame pixels, continuous
  coordinates as the labels; score), names [K] (the sidecar's keypoint order), model_sha256, crop_scale.
A record whose box gives no crop has NaN keypoints. Building resumes: records already in the file are
kept, the rest computed and the file replaced atomically every `save_every` records."""
import json
import os

import cv2
import numpy as np

from scripts import validate_tfjs as runtime

REPO = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
DEFAULT_MODEL = os.path.join(REPO, "models", "pose_estimator.onnx")


class PoseNet:
    """The pose net as the runtime runs it on one person box."""

    def __init__(self, model=DEFAULT_MODEL):
        with open(os.path.splitext(model)[0] + ".json") as f:
            self.sidecar = json.load(f)
        self.net = cv2.dnn.readNetFromONNX(model)
        self.names = list(self.sidecar["keypoints"])

    def __call__(self, image, box, crop_scale=None):
        """COCO name -> (x, y, score) in image pixels, continuous coordinates (as the labels); None
        when the box gives no crop. crop_scale: the square's side over the box's (default: the sidecar's)."""
        scale = self.sidecar["crop"]["scale"] if crop_scale is None else crop_scale
        rect = runtime.square_crop_rect(box, (image.shape[1], image.shape[0]), scale)
        if rect is None:
            return None
        self.net.setInput(runtime.movenet_blob(runtime.net_input(image, rect, self.sidecar["input"]["width"])))
        names = self.sidecar["output"]["names"]
        keypoints = runtime.movenet_decode(dict(zip(names, self.net.forward(names))), self.sidecar["output"])
        left, top, side = rect
        return {name: (left + float(x) * side, top + float(y) * side, float(score))
                for name, (y, x, score) in zip(self.names, keypoints)}


def cache_path(folder, model=DEFAULT_MODEL):
    """Named by the model's sha256 and its sidecar's crop scale: keypoints read on another crop of the
    same net are another cache."""
    with open(os.path.splitext(model)[0] + ".json") as f:
        sidecar = json.load(f)
    sha, scale = sidecar["onnx_sha256"], float(sidecar["crop"]["scale"])
    return os.path.join(folder, "pose_cache", f"pose_{sha[:16]}_crop{scale:g}.npz")


def load(folder, model=DEFAULT_MODEL):
    """image path -> keypoints [K, 3] for every cached record; {} without a cache for this model."""
    path = cache_path(folder, model)
    if not os.path.exists(path):
        return {}
    with np.load(path, allow_pickle=False) as data:
        # Each data[...] reads the whole array from the file: once, not once per record (N copies).
        images, keypoints = data["images"], data["keypoints"]
    return {str(image): keypoints[i] for i, image in enumerate(images)}


def load_required(folder, model=DEFAULT_MODEL):
    """(load(folder, model), the sidecar's keypoint names) for a classifier that reads the pose; exits
    naming the command that builds the cache when there is none."""
    cached = load(folder, model)
    if not cached:
        raise SystemExit(f"no pose cache of {model} in {folder}: run python3 -m training.cache_pose --data {folder} "
                         f"--model {model}")
    with open(os.path.splitext(model)[0] + ".json") as f:
        return cached, list(json.load(f)["keypoints"])


def _save(path, images, keypoints, names, sha, crop_scale):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = path + ".tmp.npz"
    np.savez(tmp, images=np.array(images), keypoints=np.array(keypoints, dtype=np.float32).reshape(len(images), len(names), 3),
             names=np.array(names), model_sha256=np.array(sha), crop_scale=np.array(crop_scale))
    os.replace(tmp, path)


def build(folder, records, model=DEFAULT_MODEL, save_every=500, log=print):
    """Adds the keypoints of `records` (dataset records with image and person_box) missing from the
    cache; returns the cache path and how many were computed."""
    pose = PoseNet(model)
    path = cache_path(folder, model)
    cached = load(folder, model)
    images, keypoints = list(cached), [cached[i] for i in cached]
    todo = [r for r in records if r["image"] not in cached]
    for n, record in enumerate(todo, 1):
        image = cv2.imread(os.path.join(folder, record["image"]), cv2.IMREAD_COLOR)
        if image is None:
            raise SystemExit(f"pose cache: cannot read {record['image']} of {folder}")
        found = pose(image, record["person_box"])
        row = np.full((len(pose.names), 3), np.nan, np.float32)
        if found is not None:
            row[:] = [found[name] for name in pose.names]
        images.append(record["image"])
        keypoints.append(row)
        if n % save_every == 0 or n == len(todo):
            _save(path, images, keypoints, pose.names, pose.sidecar["onnx_sha256"], pose.sidecar["crop"]["scale"])
            log(f"pose cache: {n}/{len(todo)} computed ({len(images)} in {path})")
    return path, len(todo)
