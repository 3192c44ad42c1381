#!/usr/bin/python3
"""Render the demo clip: one person at several distances performing every gesture, with pauses (the
none class) between gestures, seen by a fixed low robot camera; plus labels.jsonl keyed by frame index.

  /usr/bin/python3 -m training.synth.make_clip --out test/fixtures/demo

Writes OUT/frames/frame_00000.jpg ... (640x480) and OUT/labels.jsonl with one line per frame:
{"frame": i, "image": "frames/frame_00000.jpg", "gesture", "arm", "distance_m", "person_box", "camera",
"background", "seed"}.  Backdrops are procedural (test-split ids) so the committed clip carries no
third-party image.  Deterministic for a given --seed.
"""
import argparse
import json
import math
import os

import cv2
import numpy as np

from training.synth import backgrounds as bgs
from training.synth import body as B
from training.synth import render as R
from training.synth import scene, sensor
from training.synth.camera import Camera

GESTURE_ORDER = [g for g in B.GESTURES if g != "none"]  # the id order; none is the pause between


def segments(distances, hold, pause):
    """(distance, gesture, arm, frames) in clip order: a pause before every gesture and at the end."""
    out = []
    for k, d in enumerate(distances):
        arm = "right" if k % 2 == 0 else "left"
        for g in GESTURE_ORDER:
            out.append((d, "none", None, pause))
            out.append((d, g, arm, hold))
        out.append((d, "none", None, pause))
    return out


def blend_arm(start, end, alpha):
    """An arm `alpha` (0..1) of the way from pose `start` to pose `end` (both in direction form: u, v,
    f): the directions blended and renormalised, the finger curls blended, the hand's categorical
    traits (thumb, prop, which palm axis is given) those of the nearer pose."""
    def mix(a, b):
        return B._n((1 - alpha) * np.asarray(a, dtype=np.float64) + alpha * np.asarray(b, dtype=np.float64))
    near = start if alpha < 0.5 else end
    return B.ArmPose(u=mix(start.u, end.u), v=mix(start.v, end.v), f=mix(start.f, end.f), n=near.n, t=near.t,
                     curls=tuple((1 - alpha) * a + alpha * b for a, b in zip(start.curls, end.curls)),
                     curls2=tuple((1 - alpha) * a + alpha * b for a, b in zip(start.curls2, end.curls2)),
                     thumb=near.thumb, prop=near.prop if alpha >= 0.5 else None)


def onset_fraction(i, n_frames, onset):
    """How far the arm is raised on frame i of a gesture held n_frames with onset frames to rise and
    as many to fall: (k + 1) / (onset + 1) on the k-th frame of the rise, the same backwards at the
    end, 1 between."""
    if onset <= 0:
        return 1.0
    k = min(i, n_frames - 1 - i)
    return 1.0 if k >= onset else (k + 1) / (onset + 1)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True)
    p.add_argument("--seed", type=int, default=2024)
    p.add_argument("--distances", type=float, nargs="+", default=[4, 8, 12, 16, 20, 24])
    p.add_argument("--hold", type=int, default=6, help="frames per gesture")
    p.add_argument("--pause", type=int, default=3, help="frames of no gesture between gestures")
    p.add_argument("--quality", type=int, default=82, help="JPEG quality of the frames")
    p.add_argument("--onset", type=int, default=0,
                   help="frames over which the arm rises into each gesture and falls out of it (0: the pose "
                        "cuts in; 9-15 at 30 frames/s is a real arm's 0.3-0.5 s); the label is the gesture "
                        "throughout, and each line says how far the arm is raised ('onset')")
    p.add_argument("--bystanders", type=int, default=0,
                   help="people who make no gesture (everyday poses), standing nearer the camera than the user "
                        "at each distance: who the recognizer takes for the user (models/README.md)")
    p.add_argument("--figure", type=int, choices=scene.FIGURES, default=scene.FIGURE_LATEST,
                   help="the rendered figure's version (generate.py --figure; default %d; a clip keeps one "
                        "exposure per distance and stands on procedural ground: 3 is 2 with figure 3's girth)"
                        % scene.FIGURE_LATEST)
    a = p.parse_args(argv)
    if a.hold < 1 or a.pause < 1 or not all(1.0 <= d <= 40.0 for d in a.distances):
        p.error("--hold/--pause must be >= 1 and distances within 1-40 m")
    if not 0 <= a.onset <= a.hold // 2:
        p.error("--onset must be 0..hold/2 (%d)" % (a.hold // 2))
    if not 0 <= a.bystanders <= 3:
        p.error("--bystanders must be 0-3")
    frames_dir = os.path.join(a.out, "frames")
    os.makedirs(frames_dir, exist_ok=True)
    for name in os.listdir(frames_dir):
        if name.startswith("frame_") and name.endswith(".jpg"):
            os.remove(os.path.join(frames_dir, name))

    rng = np.random.default_rng(a.seed)
    # Bystanders draw from their own stream: the user's frames stay those of the clip without them.
    bystander_rng = np.random.default_rng([a.seed, 1])
    person = B.Body(rng)
    fov, cam_h = 62.0, 0.55  # a Go1-style head camera: low, looking slightly up
    fx = 320.0 / math.tan(math.radians(fov) / 2)
    test_ids = [r for r in range(20) if bgs.procedural_split(r) == "test"]
    frame = 0
    lines = []
    scene_cache = {}
    for segment, (d, gesture, arm, n_frames) in enumerate(segments(a.distances, a.hold, a.pause)):
        if d not in scene_cache:
            k = len(scene_cache)
            backdrop = bgs.ProceduralBackdrop(20 * (a.seed + 31 * k) + test_ids[k % len(test_ids)], d)
            lo, hi = scene._pitch_range(cam_h, min(a.distances), math.atan2(240, fx))
            cam = Camera(fx, fx, 320, 240, 640, 480, cam_h, 0.5 * (lo + hi))
            light = scene._light(rng, backdrop.stats(), backdrop.indoor, False)
            az = math.radians(rng.uniform(-12, 12))
            if backdrop.indoor:
                az = float(np.clip(az, -0.8 * (backdrop.half_w - 0.8) / d, 0.8 * (backdrop.half_w - 0.8) / d))
            # One camera per distance: exposure and white balance stay fixed, only the noise changes.
            params = sensor.sample_params(rng)
            params.update(jpeg=90, motion_len=0.0, defocus=0.0, shot=0.0008, read=0.004)
            others = []
            for b in range(a.bystanders):
                # Nearer than the user, to one side: a detector scores them higher than the user.
                db = float(bystander_rng.uniform(max(2.5, 0.35 * d), max(3.0, 0.75 * d)))
                side = 1 if b % 2 == 0 else -1
                ab = float(np.clip(az + side * bystander_rng.uniform(0.12, 0.35), -0.45, 0.45))
                if backdrop.indoor:
                    ab = float(np.clip(ab, -0.8 * (backdrop.half_w - 0.8) / db, 0.8 * (backdrop.half_w - 0.8) / db))
                pb = (db * math.sin(ab), db * math.cos(ab))
                f, _, _ = scene._person_figure(bystander_rng, "none", "right", pb,
                                               scene._facing_camera(*pb) + bystander_rng.normal(0, 0.6), {},
                                               figure=a.figure)
                others.append((f, "bystander"))
            scene_cache[d] = (backdrop, cam, backdrop.render(cam, light), light, az, params, others)
        backdrop, cam, bg, light, az, params, others = scene_cache[d]
        pose, _ = B.sample_pose(rng, gesture, arm or "right")
        if gesture == "none":
            pose, _ = B.sample_pose(rng, "none", "right")
            pose.right, pose.left = B.relaxed_arm(rng), B.relaxed_arm(rng)  # a pause: arms down
        figure_draws = dict(rng.bit_generator.state)
        cloth, bulk = scene.figure_style(a.figure).cloth_looseness, scene.figure_style(a.figure).bulk
        prims = B.build_figure(person, pose, rng, cloth_looseness=cloth, bulk=bulk)
        # With --onset the gesturing arm is posed anew on the rise and fall, from a relaxed arm of the
        # segment's own stream; the figure is rebuilt from the same draws, so only the arm moves and
        # the held frames are those of the clip without onsets.
        rising = a.onset > 0 and gesture != "none"
        if rising:
            relaxed = B.relaxed_arm(np.random.default_rng([a.seed, 3, segment]))
            raised = pose.right if arm == "right" else pose.left
        for i in range(n_frames):
            alpha = onset_fraction(i, n_frames, a.onset) if rising else (1.0 if gesture != "none" else 0.0)
            if rising:
                moving = blend_arm(relaxed, raised, alpha)
                if arm == "right":
                    pose.right = moving
                else:
                    pose.left = moving
                again = np.random.default_rng()
                again.bit_generator.state = figure_draws
                prims = B.build_figure(person, pose, again, cloth_looseness=cloth, bulk=bulk)
            # Small sway and a fresh noise draw per frame, so held gestures are not frozen copies.
            sway = rng.normal(0, 0.015, 2)
            pos = (d * math.sin(az) + sway[0], d * math.cos(az) + sway[1])
            fig = R.Figure(prims, person.mats, scene._rotz(scene._facing_camera(*pos) + 0.1 * math.sin(frame / 7.0)),
                           np.array([pos[0], pos[1], 0.0]))
            img, vis, _, _ = scene.draw_view(cam, bg, None, fig, others, light, 0.5, 0.35, a.figure)
            box = scene._box_of(vis)
            params["noise_seed"] = int(rng.integers(0, 2 ** 31 - 1))
            u8 = sensor.apply(img, params)
            name = "frames/frame_%05d.jpg" % frame
            cv2.imwrite(os.path.join(a.out, name), u8[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, a.quality])
            lines.append({"frame": frame, "image": name, "gesture": gesture, "arm": arm, "distance_m": d,
                          "person_box": box, "camera": cam.label(), "background": backdrop.id, "seed": a.seed,
                          **({"bystanders": a.bystanders} if a.bystanders else {}),
                          **({"onset": round(alpha, 3)} if a.onset else {})})
            frame += 1
    with open(os.path.join(a.out, "labels.jsonl"), "w") as f:
        for line in lines:
            f.write(json.dumps(line, sort_keys=True) + "\n")
    size = sum(os.path.getsize(os.path.join(frames_dir, n)) for n in os.listdir(frames_dir))
    print(json.dumps({"frames": frame, "bytes": size, "out": a.out}))


if __name__ == "__main__":
    main()
