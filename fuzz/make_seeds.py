#!/usr/bin/python3
"""Writes the small committed seed corpora fuzz/corpus/<target>/ (run again after changing the byte
layout of a target in fuzz/core_targets.cpp or fuzz/eval_bag.cpp; the layouts are read with
fuzz/fuzz_input.hpp: little-endian, integers in a range are a uint32 modulo the range, booleans a byte).

  /usr/bin/python3 fuzz/make_seeds.py
"""
import os
import random
import shutil
import struct

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CORPUS = os.path.join(ROOT, "fuzz", "corpus")


def write(target, name, data):
    folder = os.path.join(CORPUS, target)
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def copy(target, path):
    with open(path, "rb") as f:
        write(target, os.path.basename(path), f.read())


def u32(v):
    return struct.pack("<I", v)


def u8(v):
    return struct.pack("<B", v)


def main():
    shutil.rmtree(CORPUS, ignore_errors=True)
    rng = random.Random(9)

    # Model sidecars: the shipped detector's, a minimal classifier and a minimal HQ-Net.
    copy("sidecar", os.path.join(ROOT, "models", "person_detector.json"))
    write("sidecar", "minimal_classifier.json",
          '{"format":"urgr-model-sidecar","version":1,"model":"gvit","onnx":"gvit.onnx",'
          '"input":{"width":32,"height":32},"output":{"names":["logits"],"kind":"class_logits"},'
          '"classes":["none","pointing","thumbs_down","thumbs_up","stop","beckoning"],'
          '"crop":{"rule":"diag_over_a","a":6.5}}')
    write("sidecar", "minimal_hqnet.json",
          '{"format":"urgr-model-sidecar","version":1,"model":"hqnet","onnx":"hqnet.onnx",'
          '"input":{"name":"input","width":32,"height":32,"scale":0.00392156862745098,"color_order":"BGR"},'
          '"output":{"names":["restored"],"kind":"image","width":32,"height":32},'
          '"preprocess":{"canny":{"input":"edges","gaussian_sigma":1.4,"low":0.1,"high":0.3}}}')

    # Behaviour YAML: the shipped config, an empty document and a remapped one.
    copy("behavior_yaml", os.path.join(ROOT, "config", "behavior.yaml"))
    write("behavior_yaml", "empty.yaml", "")
    write("behavior_yaml", "remapped.yaml",
          "rate_hz: 100\nrecognition: {agreement_k: 2, agreement_n: 3, require_onset: true}\n"
          "gestures:\n  thumbs_up: {behavior: side_step, speed_mps: 0.5}\n  pointing: {behavior: keep}\n")

    # Crop boxes: inside, on each edge, beyond the frame, degenerate; layout
    # 4 float box, u32 W, u32 H, u8 raw-a flag (0) + u32 a*100, u32 out w, u32 out h.
    boxes = [(300, 100, 80, 250), (-40, 200, 90, 200), (600, -30, 80, 300), (0, 0, 640, 480),
             (700, 500, 20, 20), (320, 240, 0, 0), (-1e9, -1e9, 2e9, 2e9)]
    for i, box in enumerate(boxes):
        write("crop", "box_%d" % i, struct.pack("<4f", *box) + u32(640) + u32(480) + u8(0) + u32(650) + u32(224) + u32(224))

    # Recognizer frames: each pipeline, 8UC3 frames of common and odd sizes, one grey and one float
    # frame; layout u32 pipeline, u32 w, u32 h, u8 bgr flag (1 = 8UC3; else u32 depth, u32 channels),
    # u8 view flag, u32 camera kind (0 none, 1 field of view), 4 floats (the pose pipeline's box), pixel bytes.
    frames = [(0, 64, 48), (1, 96, 96), (2, 640, 480), (3, 16, 16), (4, 320, 240), (5, 640, 480), (4, 1024, 16)]
    for i, (pipeline, w, h) in enumerate(frames):
        pixels = bytes(rng.randrange(256) for _ in range(97))
        write("recognizer", "frame_%d" % i, u32(pipeline) + u32(w) + u32(h) + u8(1) + u8(i % 2) + u32(1) + pixels)
    # The body-pose pipeline (6): a frame, then the box read directly (4 floats), then pixels.
    pose_rng = random.Random(17)  # its own generator: the other targets' seeds stay as they were
    for i, box in enumerate([(100, 50, 200, 380), (float("nan"), 0, 10, 10), (-50, -50, 2000, 2000), (0, 0, 0, 0)]):
        pixels = bytes(pose_rng.randrange(256) for _ in range(97))
        write("recognizer", "pose_%d" % i, u32(6) + u32(320) + u32(240) + u8(1) + u8(0) + u32(1) +
              struct.pack("<4f", *box) + pixels)
    write("recognizer", "grey", u32(1) + u32(64) + u32(64) + u8(0) + u32(0) + u32(1) + u8(0) + u32(0) + b"\x80")
    write("recognizer", "float", u32(0) + u32(64) + u32(64) + u8(0) + u32(5) + u32(3) + u8(0) + u32(0) + b"\x00\x00\x80\x3f")

    # Bag recipes (fuzz/eval_bag.cpp): random bytes after a message count.
    for i in range(4):
        write("eval_bag", "bag_%d" % i, u32(4 + 5 * i) + bytes(rng.randrange(256) for _ in range(120 + 80 * i)))

    # Gesture message streams (fuzzBehaviorMessages): a plausible beckoning that walks, then the outside
    # tester's messages: bearing NaN, distance 1e9 and inf, probabilities of the wrong length or NaN.
    write("behavior_messages", "walk", message())
    write("behavior_messages", "bearing_nan", message(bearing=nan()))
    write("behavior_messages", "distance_1e9", message(distance=raw(1e9)))
    write("behavior_messages", "distance_inf", message(distance=raw(float("inf"))))
    write("behavior_messages", "walk_then_bearing_nan", message() + message(gesture=0, bearing=nan()))
    write("behavior_messages", "walk_then_bearing_inf", message() + message(gesture=0, bearing=raw(float("inf"))))
    write("behavior_messages", "probabilities_3", message(probabilities=[plausible(1000)] * 3))
    write("behavior_messages", "probabilities_nan", message(probabilities=[plausible(900)] + [nan()] * 5))
    write("behavior_messages", "upper_case_name", message(name="BECKONING"))


# fuzzBehaviorMessages' layout: each double is a u32 selector (0: the next 8 bytes as a double,
# 1: NaN, 2: plausible, then a u32 in 0..1000 across the plausible range).
def raw(value):
    return u32(0) + struct.pack("<d", value)


def nan():
    return u32(1)


def plausible(thousandths):
    return u32(2) + u32(thousandths)


NAMES = ["none", "pointing", "thumbs_down", "thumbs_up", "stop", "beckoning", "BECKONING", "", "wave"]


def message(gesture=5, name=None, confidence=None, probabilities=None, user_found=True, user_id=1,
            distance=None, bearing=None, repeats=12):
    data = u32(gesture)
    data += u8(1) if name is None else u8(0) + u32(NAMES.index(name))
    data += confidence or plausible(1000)
    if probabilities is None:
        probabilities = [plausible(0)] * 6
        probabilities[gesture % 6] = plausible(1000)
    data += u32(len(probabilities)) + b"".join(probabilities)
    data += u8(1) if user_found else u8(0) + u8(0)
    data += u32(user_id + 1) + u32(1)               # user id, arm "left"
    data += distance or plausible(300)              # ~9 m
    data += u32(1)                                  # not an upper bound
    data += bearing or plausible(600)               # ~0.12 rad
    data += u32(repeats - 1) + u32(1)               # held for `repeats` frames; no enable
    return data


if __name__ == "__main__":
    main()
