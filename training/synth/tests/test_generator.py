"""Tests of the synthetic data generator.  Run: /usr/bin/python3 -m unittest discover -s training/synth/tests"""
import contextlib
import io
import json
import math
import os
import tempfile
import unittest

import cv2
import numpy as np


from training.synth import add_hand_boxes, backgrounds, generate, primitives, scene
from training.synth.body import GESTURES


def _run_cli(args):
    err = io.StringIO()
    out = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        rc = generate.main(args)
    return rc, json.loads(out.getvalue().strip().splitlines()[-1])


class PrimitiveTest(unittest.TestCase):
    def test_round_cone_hits_lie_on_the_surface_and_misses_never_touch_it(self):
        rng = np.random.default_rng(0)
        d = rng.normal(size=(20000, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        o = rng.normal(size=(20000, 3)) * 2
        a, b = np.array([0.1, 0.2, 0.3]), np.array([0.5, -0.3, 0.4])
        for ra, rb in ((0.3, 0.1), (0.1, 0.3), (0.2, 0.2)):
            outside = primitives.sd_round_cone(o, a, b, ra, rb) > 0
            t, nx, ny, nz = primitives.round_cone(o[:, 0], o[:, 1], o[:, 2], d[:, 0], d[:, 1], d[:, 2], a, b, ra, rb)
            hit = np.isfinite(t) & outside
            self.assertGreater(hit.sum(), 50)
            p = o[hit] + t[hit, None] * d[hit]
            self.assertLess(np.abs(primitives.sd_round_cone(p, a, b, ra, rb)).max(), 1e-9)
            miss = ~np.isfinite(t) & outside
            ts = np.linspace(0, 6, 300)
            pts = o[miss][:, None, :] + ts[None, :, None] * d[miss][:, None, :]
            closest = primitives.sd_round_cone(pts.reshape(-1, 3), a, b, ra, rb).reshape(-1, 300).min(axis=1)
            self.assertGreater(closest.min(), -0.01)


class SampleTest(unittest.TestCase):
    opts = scene.Options(distance_min=2, distance_max=28, hr_size=128)

    def test_one_seed_gives_the_same_image(self):
        a = scene.render_sample(12345, "train", self.opts)
        b = scene.render_sample(12345, "train", self.opts)
        np.testing.assert_array_equal(a["image"], b["image"])
        np.testing.assert_array_equal(a["hr_image"], b["hr_image"])
        self.assertEqual(json.dumps(a["label"], sort_keys=True), json.dumps(b["label"], sort_keys=True))
        c = scene.render_sample(12346, "train", self.opts)
        self.assertFalse(np.array_equal(a["image"], c["image"]))

    def test_labels_follow_the_dataset_format_and_crop_rule(self):
        for seed in range(6):
            s = scene.render_sample(seed, "val", self.opts)
            L = s["label"]
            self.assertEqual(s["image"].shape, (480, 640, 3))
            self.assertEqual(s["hr_image"].shape, (128, 128, 3))
            self.assertIn(L["gesture"], GESTURES)
            self.assertEqual(L["arm"] is None, L["gesture"] == "none")
            self.assertTrue(2.0 <= L["distance_m"] <= 28.0)
            x, y, w, h = L["person_box"]
            self.assertTrue(0 <= x and 0 <= y and x + w <= 640 and y + h <= 480 and w > 0 and h > 0)
            m = math.hypot(w, h) / 6.5
            cx0, cy0, cw, ch = L["hr_crop"]
            self.assertEqual(cx0, max(0, math.floor(x - m)))
            self.assertEqual(cx0 + cw, min(640, math.ceil(x + w + m)))
            self.assertEqual(cy0, max(0, math.floor(y - m)))
            self.assertEqual(cy0 + ch, min(480, math.ceil(y + h + m)))
            for k in ("fx", "fy", "cx", "cy", "height_m", "pitch_rad"):
                self.assertIn(k, L["camera"])
            self.assertEqual(L["split"], "val")
            self.assertTrue(L["background_licence"])

    def test_zoomed_pair_shows_the_same_region_as_the_webcam_crop(self):
        for seed in range(4):
            s = scene.render_sample(seed, "train", scene.Options(hr_size=128, edge_p={}))
            x, y, w, h = s["label"]["hr_crop"]
            lr = s["image"][y:y + h, x:x + w].astype(np.float32)
            hr = cv2.resize(s["hr_image"], (w, h), interpolation=cv2.INTER_AREA).astype(np.float32)
            shift = max(2, w // 4)
            aligned = np.abs(lr - hr).mean()
            shifted = np.abs(lr[:, shift:] - hr[:, :-shift]).mean()
            self.assertLess(aligned, 0.6 * shifted, "seed %d" % seed)

    def test_hand_box_is_the_gesturing_hand(self):
        # A pointing arm reaches sideways: its hand lies at the far side of the person box, on the
        # image left for the right arm of a person facing the camera, at shoulder height.
        for arm, side in (("right", -1), ("left", 1)):
            for seed in range(2):
                opts = scene.Options(4, 5, 0, edge_p={}, gesture="pointing", arm=arm)
                label = scene.render_sample(seed, "train", opts)["label"]
                x, y, w, h = label["person_box"]
                hx, hy, hw, hh = label["hand_box"]
                self.assertGreater(side * (hx + hw / 2 - (x + w / 2)), 0.3 * w, (arm, seed))
                self.assertLess(abs(hy + hh / 2 - (y + 0.2 * h)), 0.15 * h, (arm, seed))
                self.assertTrue(0 < hw < 0.3 * h and 0 < hh < 0.3 * h, (arm, seed))
                # Posing alone (add_hand_boxes.py) gives the rendered label's box.
                self.assertEqual(scene.render_sample(seed, "train", opts, hand_box_only=True)["hand_box"],
                                 label["hand_box"])
                self.assertEqual(label["hand_visible"], 1.0, "nothing stands in front of the hand")
        none = scene.render_sample(0, "train", scene.Options(4, 5, 0, edge_p={}, gesture="none"))["label"]
        self.assertIsNone(none["hand_box"])
        self.assertIsNone(none["hand_visible"])

    def test_joints_are_the_figures_skeleton_in_image_pixels(self):
        # The 13 COCO joints, in the person box; the gesturing arm's wrist beside its hand box, the
        # figure's right side on the image left (it faces the camera), head above the ankles.
        names = {"nose"} | {f"{s}_{j}" for s in ("left", "right")
                            for j in ("shoulder", "elbow", "wrist", "hip", "knee", "ankle")}
        for arm in ("right", "left"):
            for seed in range(2):
                opts = scene.Options(4, 6, 0, edge_p={}, gesture="pointing", arm=arm)
                label = scene.render_sample(seed, "train", opts)["label"]
                joints = label["joints"]
                self.assertEqual(set(joints), names)
                x, y, w, h = label["person_box_full"]  # amodal, as the joints
                for name, (u, v) in joints.items():
                    if not (0 <= u < 640 and 0 <= v < 480):
                        continue  # a joint past the frame's edge (a near figure cut by it)
                    self.assertTrue(x - 0.1 * w <= u <= x + 1.1 * w and y - 0.05 * h <= v <= y + 1.05 * h,
                                    (arm, seed, name, u, v, label["person_box_full"]))
                hx, hy, hw, hh = label["hand_box"]
                wu, wv = joints[f"{arm}_wrist"]
                self.assertLess(math.hypot(wu - (hx + hw / 2), wv - (hy + hh / 2)), max(hw, hh), (arm, seed))
                self.assertLess(joints["right_shoulder"][0], joints["left_shoulder"][0])
                self.assertLess(joints["nose"][1], joints["left_ankle"][1] - 0.8 * h)

    def test_the_figure_has_a_face_in_front_of_its_head(self):
        # Eyes (whites and pupils) and mouth proud of the head's front (the figure faces +y), so that
        # they show; untextured materials.
        from training.synth import body as body_mod
        for seed in range(3):
            rng = np.random.default_rng(seed)
            figure = body_mod.Body(rng)
            pose = body_mod.sample_pose(rng, "none", "right")[0]
            pose.head_yaw = pose.head_pitch = 0.0
            prims = body_mod.build_figure(figure, pose, rng)
            head = max((p for p in prims if p.part == body_mod.PART_HEAD and p.mat == figure.skin),
                       key=lambda p: float(np.prod(p.r)))  # the skull, the largest skin ellipsoid of the head
            eyes = [p for p in prims if p.mat in (figure.eye, figure.eye_white)]
            self.assertEqual(len(eyes), 4)
            self.assertEqual(len([p for p in prims if p.mat == figure.lips]), 1)
            for p in eyes + [q for q in prims if q.mat == figure.lips]:
                front = p.c + p.R @ np.array([0.0, p.r[1], 0.0])
                local = head.R.T @ (front - head.c) / head.r
                self.assertGreater(float(local @ local), 1.0, "a face part hidden inside the head")
                self.assertGreater(float((head.R.T @ (p.c - head.c))[1]), 0.0, "the face is on the front")
            for mat in (figure.eye, figure.eye_white, figure.lips):
                self.assertEqual(figure.mats[mat]["noise"], 0.0)

    def test_ambient_occlusion_darkens_a_surface_beside_what_stands_in_front_of_it(self):
        from types import SimpleNamespace
        from training.synth import render
        cam = SimpleNamespace(fx=500.0)
        H, W = 60, 80
        pid = np.zeros((H, W), np.int16)
        pid[:, 70:] = -1  # background on the right
        t = np.full((H, W), 5.0, np.float32)
        t[:, 30:34] = 4.8  # a bar (an arm) 20 cm in front of the plane (the torso)
        t[pid < 0] = np.inf
        dirs = (np.zeros((H, W)), np.zeros((H, W)), np.ones((H, W)))
        sky = render.ambient_occlusion(t, dirs, pid, cam, ss=1, radius_m=0.1)  # 10 px at 5 m
        self.assertTrue(np.all(sky[pid < 0] == 1.0))
        self.assertTrue(np.all(sky[:, 30:34] == 1.0), "nothing stands in front of the bar")
        self.assertLess(sky[30, 28], 0.9, "the plane right beside the bar")
        self.assertLess(sky[30, 28], sky[30, 24])
        self.assertEqual(sky[30, 5], 1.0, "the plane far from the bar")
        self.assertTrue(np.all((sky >= 0) & (sky <= 1)))
        t[:, 30:34] = 4.0  # a metre in front: another object, not a body part beside the surface
        self.assertTrue(np.all(render.ambient_occlusion(t, dirs, pid, cam, ss=1, radius_m=0.1) == 1.0))

    def test_the_figure_is_darker_where_its_parts_crowd_and_nowhere_brighter(self):
        from training.synth import body as body_mod, camera, render
        rng = np.random.default_rng(3)
        figure = body_mod.Body(rng)
        pose = body_mod.sample_pose(rng, "thumbs_up", "right")[0]
        prims = body_mod.build_figure(figure, pose, rng)
        fig = render.Figure(prims, figure.mats, scene._rotz(math.pi), np.array([0.0, 4.0, 0.0]))  # facing the camera
        cam = camera.Camera.from_fov(70, 640, 480, height_m=1.2, pitch_rad=0.0)
        light = render.Light([0.3, -0.5, 0.8], (0.2, 0.2, 0.2), (1.0, 1.0, 1.0), (0.3, 0.3, 0.3))
        lit, cov, rect, _ = render.render_figure(fig, cam, light, 1.0, occlusion=False)
        occluded, cov2, rect2, _ = render.render_figure(fig, cam, light, 1.0)
        self.assertEqual(rect, rect2)
        np.testing.assert_array_equal(cov, cov2)
        self.assertTrue(np.all(occluded <= lit + 1e-6))
        darker = ((lit - occluded).max(axis=2) > 0.02).sum() / (cov > 0).sum()
        self.assertGreater(darker, 0.1)  # the arms' and legs' insides, the torso beside them (~0.45)
        self.assertLess(darker, 0.8)  # not the whole figure

    def test_the_figure_versions_place_the_same_scene_and_shape_and_shade_it_apart(self):
        placements = set()
        for seed in range(21, 29):
            one = scene.render_sample(seed, "val", scene.Options(3, 6, 0, figure=1))
            two = scene.render_sample(seed, "val", scene.Options(3, 6, 0, figure=2))
            a, b = one["label"], two["label"]
            for key in ("gesture", "arm", "distance_m", "camera", "background", "sensor", "none_pose"):
                self.assertEqual(a[key], b[key], key)
            self.assertNotIn("arm_placement", a)
            self.assertFalse(np.array_equal(one["image"], two["image"]))
            placement = b["arm_placement"]
            placements.add(placement)
            if a["gesture"] == "none":
                self.assertIsNone(placement)
                self.assertEqual(a["joints"], b["joints"])
                continue
            moved = {name for name in a["joints"] if a["joints"][name] != b["joints"][name]}
            if placement == "default":
                self.assertEqual(moved, set(), seed)
            else:  # only the gesturing arm moves
                self.assertIn(placement, scene.B.ARM_PLACEMENTS[a["gesture"]])
                self.assertTrue(moved <= {a["arm"] + "_elbow", a["arm"] + "_wrist"}, (seed, moved))
        self.assertGreater(len(placements - {None, "default"}), 0, placements)
        self.assertEqual(scene.figure_style(1), (1.0, False, 0.0, False, False, 1.0))
        self.assertEqual(scene.figure_style(2), (scene.B.CLOTH_LOOSENESS, True, scene.B.ARM_VARIETY, False, False, 1.0))
        self.assertEqual(scene.figure_style(3),
                         (scene.B.CLOTH_LOOSENESS, True, scene.B.ARM_VARIETY, True, True, scene.B.BULK))
        # Folders made before the versions are figure 1 and resume as such; later versions are recorded.
        self.assertNotIn("figure", scene.Options(figure=1).describe())
        self.assertEqual(scene.Options().describe()["figure"], scene.FIGURE_LATEST)
        with self.assertRaisesRegex(ValueError, "figure"):
            scene.Options(figure=4)

    def test_figure_3_exposes_figure_2s_scenes_as_a_webcam_would_with_a_broader_figure(self):
        exposures = []
        for seed in range(40, 52):
            two = scene.render_sample(seed, "val", scene.Options(3, 6, 0, photo_fraction=0.0, figure=2))
            three = scene.render_sample(seed, "val", scene.Options(3, 6, 0, photo_fraction=0.0, figure=3))
            a, b = two["label"], three["label"]
            for key in ("gesture", "arm", "distance_m", "camera", "background", "arm_placement"):
                self.assertEqual(a[key], b[key], key)
            # The girth widens the torso and sets the shoulders apart; legs and head stand where they did.
            for joint in ("nose", "left_hip", "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle"):
                self.assertEqual(a["joints"][joint], b["joints"][joint], joint)
            span = lambda lab: abs(lab["joints"]["left_shoulder"][0] - lab["joints"]["right_shoulder"][0])  # noqa: E731
            self.assertGreater(span(b), span(a))
            self.assertNotIn("auto_exposure", a["sensor"])
            gain = b["sensor"]["auto_exposure"]
            lo, hi = scene.AE_GAIN
            self.assertTrue(lo <= gain <= (1.0 if "poor_light" in b["edge_cases"] else hi), gain)
            exposures.append(gain)
            # The frame moved the way the gain says (the same noise seed: the sensor's draws match).
            ratio = float(three["image"].mean()) / max(float(two["image"].mean()), 1.0)
            if gain > 1.15:
                self.assertGreater(ratio, 1.03, (seed, gain))
            elif gain < 0.85:
                self.assertLess(ratio, 0.97, (seed, gain))
        self.assertGreater(max(exposures) - min(exposures), 0.2, exposures)  # scenes differ in brightness

    def test_auto_exposure_meters_the_frame_toward_its_target_within_the_gains_range(self):
        rng = lambda: np.random.default_rng(0)  # noqa: E731
        mid = float(np.random.default_rng(0).uniform(*scene.AE_TARGET))
        for lin in (0.05, 0.12, 0.3):
            frame = np.full((48, 64, 3), scene.R.lin_to_srgb(np.float32(lin)), dtype=np.float32)
            gain = scene.auto_exposure_gain(frame, rng(), False)
            self.assertAlmostEqual(gain, mid / lin, delta=0.02 * mid / lin)
            lifted = scene.exposed(frame, gain)
            self.assertAlmostEqual(float(scene.R.srgb_to_lin(lifted).mean()), mid, delta=0.01)
        dark = np.full((48, 64, 3), 0.01, dtype=np.float32)
        self.assertEqual(scene.auto_exposure_gain(dark, rng(), False), scene.AE_GAIN[1])
        self.assertEqual(scene.auto_exposure_gain(dark, rng(), True), 1.0)  # poor light stays dark
        bright = np.ones((48, 64, 3), dtype=np.float32)
        self.assertEqual(scene.auto_exposure_gain(bright, rng(), False), scene.AE_GAIN[0])
        # Centre-weighted: a bright patch in the middle meters brighter than the same patch in a corner.
        centre, corner = np.full((48, 64, 3), 0.1, np.float32), np.full((48, 64, 3), 0.1, np.float32)
        centre[16:32, 21:43] = 0.8
        corner[0:16, 0:22] = 0.8
        self.assertLess(scene.auto_exposure_gain(centre, rng(), False), scene.auto_exposure_gain(corner, rng(), False))

    def test_figure_3_stands_feet_only_inside_a_photos_ground_outline(self):
        entry = next(e for e in backgrounds.PHOTOS if e[0] == "opencv/leuvenA")
        img = scene._Ctx.photos.get(entry[1])
        inside = outside_old_rule = refused = 0
        for seed in range(60):
            rng = np.random.default_rng(seed)
            fx = 500.0
            prange = scene._pitch_range(1.2, 15.0, math.atan2(240, fx))
            bd = backgrounds.PhotoBackdrop(entry, img, rng, 640, 480, fx, 240.0, prange, ground_outline=True)
            self.assertIsNone(backgrounds.PhotoBackdrop(entry, img, np.random.default_rng(seed), 640, 480, fx,
                                                        240.0, prange).outline)
            cam = scene.Camera(fx, fx, 320.0, 240.0, 640, 480, float(rng.uniform(0.5, 1.8)), bd.pitch)
            contour = bd.outline.astype(np.float32).reshape(-1, 1, 2)
            for d in (4.0, 9.0, 16.0, 25.0):
                u = float(rng.uniform(0.15, 0.85)) * 640
                pos, _ = scene._stand_inside_outline(bd, cam, u, d)
                # Where the rule of rows and x range alone would have put these feet:
                az = math.atan2(u - cam.cx, cam.fx)
                old_u, old_v = cam.project_world([d * math.sin(az), d * math.cos(az), 0.0])[:2]
                if old_v >= bd.ground_rows()[1] and cv2.pointPolygonTest(contour, (old_u, old_v), False) < 0:
                    outside_old_rule += 1
                if pos is None:
                    refused += 1
                    continue
                fu, fv = cam.project_world([pos[0], pos[1], 0.0])[:2]
                self.assertGreaterEqual(cv2.pointPolygonTest(contour, (float(fu), float(fv)), False), 0, (seed, d))
                self.assertTrue(0.1 * 640 <= fu <= 0.9 * 640)
                inside += 1
        self.assertGreater(inside, 60)
        self.assertGreater(outside_old_rule, 10)  # the outline matters: the old rule stood feet on walls
        self.assertGreater(refused, 0)
        # A row is cut into the outline's stretches, left to right (the sunset's stone table splits it).
        sunset = next(e for e in backgrounds.PHOTOS if e[0] == "lomiri/sunset")
        bd = backgrounds.PhotoBackdrop(sunset, scene._Ctx.photos.get(sunset[1]), np.random.default_rng(1), 640, 480,
                                       500.0, 240.0, (-0.05, 0.05), ground_outline=True)
        row = (0.85 * bd.img.shape[0] - bd.y0) / bd.k
        spans = bd.standable_spans(row)
        self.assertEqual(len(spans), 2, spans)
        self.assertLess(spans[0][1], spans[1][0])
        self.assertEqual(bd.standable_spans((0.5 * bd.img.shape[0] - bd.y0) / bd.k), [])  # the sky

    def test_every_arm_placement_keeps_the_gesture_on_its_arms_side(self):
        # Pointing steps the robot toward the pointing arm's side: every placement reaches out that way
        # (the figure's right is +x in its own frame), and every placement keeps the class's hand shape.
        from training.synth import body as body_mod
        for gesture, placements in body_mod.ARM_PLACEMENTS.items():
            base = body_mod.gesture_arm(gesture, np.random.default_rng(0))
            for placement in placements:
                for seed in range(5):
                    rng = np.random.default_rng(seed)
                    figure = body_mod.Body(rng)
                    pose = body_mod.sample_pose(rng, gesture, "right")[0]
                    pose.right = body_mod.placed_arm(gesture, placement, np.random.default_rng(seed))
                    pose.twist = pose.lean = pose.side_lean = 0.0
                    joints = {}
                    body_mod.build_figure(figure, pose, rng, joints)
                    reach = joints["right_wrist"][0] - joints["right_shoulder"][0]
                    if gesture == "pointing":
                        self.assertGreater(reach, 0.25, (placement, seed))
                    self.assertEqual(pose.right.thumb, base.thumb, (gesture, placement))
                    if gesture == "pointing":  # the index out, the other fingers curled
                        self.assertEqual(pose.right.curls[1:], base.curls[1:])
                    elif gesture.startswith("thumbs"):  # a fist
                        self.assertEqual(pose.right.curls, body_mod.FIST)
        with self.assertRaises(ValueError):
            body_mod.placed_arm("stop", "raised_palm_in", np.random.default_rng(0))

    def test_sleeves_and_trouser_legs_stand_off_the_limbs_they_cover(self):
        from training.synth import body as body_mod
        rng = np.random.default_rng(4)
        figure = body_mod.Body(rng)
        pose = body_mod.sample_pose(rng, "none", "right")[0]

        def radii(sleeve, shorts):
            figure.sleeve, figure.shorts = sleeve, shorts
            joints = {}
            prims = body_mod.build_figure(figure, pose, np.random.default_rng(9), joints)

            def cone_between(a, b):
                found = [p for p in prims if p.kind == "cone" and np.allclose(p.a, joints[a])
                         and np.allclose(p.b, joints[b])]
                self.assertEqual(len(found), 1, (a, b))
                return found[0]
            return (cone_between("right_elbow", "right_wrist").rb, cone_between("right_shoulder", "right_elbow").ra,
                    cone_between("right_hip", "right_knee").rb)

        bare = radii(0.45, True)  # short sleeves, shorts
        covered = radii(2.0, False)  # long sleeves, trousers
        for b, c in zip(bare, covered):
            self.assertAlmostEqual(c / b, body_mod.CLOTH_LOOSENESS)
        self.assertGreater(body_mod.CLOTH_LOOSENESS, 1.0)

    def test_hand_visibility_counts_what_covers_the_hand_and_the_frame_edge(self):
        amodal = np.zeros((20, 30), np.float32)
        amodal[5:15, 10:20] = 1.0
        visible = amodal.copy()
        self.assertEqual(scene.hand_visibility(visible, amodal, [10, 5, 10, 10], 30, 20), 1.0)
        visible[5:15, 10:15] = 0.0  # something nearer covers the left half
        self.assertEqual(scene.hand_visibility(visible, amodal, [10, 5, 10, 10], 30, 20), 0.5)
        # A box half past the right edge: only the part in the frame can be seen.
        amodal[:, 25:] = visible[:, 25:] = 1.0
        self.assertEqual(scene.hand_visibility(visible, amodal, [25, 5, 10, 10], 30, 20), 0.5)
        self.assertEqual(scene.hand_visibility(visible, amodal, [40, 5, 10, 10], 30, 20), 0.0)

    def test_a_passer_by_can_hide_the_gesturing_hand(self):
        shares = []
        for seed in range(8):
            try:
                label = scene.render_sample(seed, "train", scene.Options(8, 12, 0, edge_p={}, gesture="stop",
                                                                         force_edge=["passer"]))["label"]
            except RuntimeError:  # no room for a passer-by in this scene
                continue
            shares.append(label["hand_visible"])
        self.assertTrue(all(0.0 <= v <= 1.0 for v in shares), shares)
        self.assertLess(min(shares), 0.5, shares)

    def test_far_people_are_small_and_near_people_large(self):
        far = scene.render_sample(7, "train", scene.Options(24, 25, 0, edge_p={}))
        near = scene.render_sample(7, "train", scene.Options(5, 5.5, 0, edge_p={}))
        self.assertLess(far["label"]["person_box"][3], 80)
        self.assertGreater(near["label"]["person_box"][3], 150)

    def test_bad_options_are_rejected_with_the_value_named(self):
        with self.assertRaisesRegex(ValueError, "distance"):
            scene.Options(distance_min=10, distance_max=5)
        with self.assertRaisesRegex(ValueError, "waving"):
            scene.Options(gesture="waving")
        with self.assertRaisesRegex(ValueError, "split"):
            scene.render_sample(1, "training", self.opts)


class RealismTest(unittest.TestCase):
    def test_the_shipped_pose_net_finds_the_rendered_shoulders_where_the_labels_put_them(self):
        # Near renders: MoveNet's shoulders lie within a few hundredths of the box height of the
        # labelled joints (measured ~0.02 at 2-10 m); a joint label in the wrong place or frame fails.
        from training.synth import realism
        with tempfile.TemporaryDirectory() as out:
            rc, _ = _run_cli(["--out", out, "--split", "val", "--seed", "5", "--count", "4", "--distance-min", "4",
                              "--distance-max", "6", "--workers", "1", "--hr-size", "0", "--no-edge-cases"])
            self.assertEqual(rc, 0)
            with open(os.path.join(out, "labels.jsonl")) as f:
                records = [json.loads(line) for line in f]
            tally = realism.measure(records, out, realism.PoseNet())
        self.assertEqual(sum(t["records"] for t in tally.values()), 4)
        shoulders = [e for t in tally.values() for e in t["shoulder"]]
        self.assertEqual(len(shoulders), 8)
        self.assertLess(float(np.median(shoulders)), 0.06)


    def test_detector_recall_is_counted_over_every_user_and_over_the_fully_visible_ones(self):
        from training.synth import realism
        whole = {"person_box": [10, 10, 20, 50], "person_box_full": [10, 10, 20, 50], "edge_cases": [],
                 "hand_visible": 1.0}
        records = [dict(whole, image="a.jpg", distance_m=3.0),
                   dict(whole, image="b.jpg", distance_m=3.5, person_box=[0, 10, 12, 50],
                        person_box_full=[-8, 10, 20, 50]),  # cut by the frame's edge
                   dict(whole, image="c.jpg", distance_m=4.0, edge_cases=["occluder"]),
                   dict(whole, image="d.jpg", distance_m=12.0)]
        self.assertEqual([realism.fully_visible(r) for r in records], [True, False, False, True])
        self.assertTrue(realism.fully_visible(dict(whole, hand_visible=None)), "a `none` record has no hand")
        with tempfile.TemporaryDirectory() as out:
            path = os.path.join(out, "records.jsonl")
            with open(path, "w") as f:
                for image, missed in (("a.jpg", False), ("b.jpg", True), ("c.jpg", True), ("d.jpg", True)):
                    f.write(json.dumps({"image": image, **({"person_missed": True} if missed else {})}) + "\n")
            recall = realism.recall_from_records(path, records)
            hits = realism.detector_hits(path, [dict(r, background="opencv/leuvenA" if r["image"] == "a.jpg"
                                                     else "outdoor/7", background_kind="photo"
                                                     if r["image"] == "a.jpg" else "outdoor") for r in records])
        self.assertEqual(recall["2-5"], (1 / 3, 1.0, 1))
        self.assertEqual(recall["10-15"], (0.0, 0.0, 1))
        # The targets read the fully visible users only (a and d), each against its goal and range.
        wrists = {"2-5": {"own_visible": [True, True, False]}, "5-10": {"own_visible": [True]},
                  "10-15": {"own_visible": [False]}, "15-20": {"own_visible": [True]}, "20-25": {"own_visible": [True]}}
        rows = realism.target_rows(wrists, hits)
        self.assertEqual([(r[0].split()[0], r[1], r[2], r[3], r[4]) for r in rows],
                         [("detector", (2, 20), 0.5, 2, 0.90), ("wrist", (2, 10), 0.75, 4, 0.90),
                          ("wrist", (10, 20), 0.5, 2, 0.70)])
        self.assertEqual(realism.recall_by_backdrop(hits), {"opencv/leuvenA": (1.0, 1), "outdoor": (0.0, 1)})
        self.assertIsNone(realism.target_rows(wrists, [])[0][2])  # no detector records: nothing claimed


class SplitTest(unittest.TestCase):
    def test_backdrops_of_different_splits_never_overlap(self):
        ids = {s: {p[0] for p in backgrounds.PHOTOS if p[8] == s} for s in backgrounds.SPLITS}
        self.assertFalse(ids["train"] & ids["test"] or ids["train"] & ids["val"] or ids["val"] & ids["test"])
        for s in backgrounds.SPLITS:
            self.assertTrue(ids[s], "split %s has no photo backdrops" % s)
        residues = {s: {r for r in range(20) if backgrounds.procedural_split(r) == s} for s in backgrounds.SPLITS}
        self.assertFalse(residues["train"] & residues["test"])
        for seed in range(10):
            s = scene.render_sample(generate.sample_seed(0, "test", seed), "test", scene.Options(hr_size=0))
            self.assertNotIn(s["label"]["background"], ids["train"])
            if s["label"]["background"].startswith("procedural/"):
                self.assertEqual(backgrounds.procedural_split(int(s["label"]["background"].rsplit("/", 1)[1])), "test")

    def test_seeds_differ_between_splits(self):
        self.assertNotEqual(generate.sample_seed(0, "train", 5), generate.sample_seed(0, "test", 5))
        self.assertEqual(generate.sample_seed(3, "val", 9), generate.sample_seed(3, "val", 9))


class ClutterTest(unittest.TestCase):
    """Clutter textures on the train split's procedural scenes: only there, drawn from a generator of
    their own (everything else in the frame is what it was without them), read from .edj archives
    too. A texture made here stands in for the packaged photos, which CI does not install."""

    def setUp(self):
        folder = tempfile.mkdtemp(prefix="urgr_clutter_test_")
        self.addCleanup(__import__("shutil").rmtree, folder, ignore_errors=True)
        rng = np.random.default_rng(0)
        texture = (rng.random((96, 128, 3)) * 255).astype(np.uint8)  # busy, like foliage
        self.png = os.path.join(folder, "texture.png")
        cv2.imwrite(self.png, texture)
        ok, jpeg = cv2.imencode(".jpg", texture)
        self.edj = os.path.join(folder, "theme.edj")
        thumb = cv2.imencode(".jpg", texture[:8, :8])[1].tobytes()
        with open(self.edj, "wb") as f:  # an archive header, a thumbnail, then the photo
            f.write(b"\x1e\xe7\x0c\x11junk" + thumb + b"more junk" + jpeg.tobytes() + b"tail")
        self.saved = backgrounds.CLUTTER
        backgrounds.CLUTTER = [("test/noise", self.png, "CC0 (test)")]
        backgrounds._TEXTURES.clear()
        self.addCleanup(setattr, backgrounds, "CLUTTER", self.saved)
        self.addCleanup(backgrounds._TEXTURES.clear)

    def test_only_train_scenes_get_clutter_and_nothing_else_moves(self):
        opts = {f: scene.Options(hr_size=0, photo_fraction=0.0, clutter_fraction=f) for f in (0.0, 1.0)}
        changed = 0
        for i in range(6):
            seed = generate.sample_seed(0, "train", i)
            plain, cluttered = (scene.render_sample(seed, "train", opts[f]) for f in (0.0, 1.0))
            self.assertIsNone(plain["label"]["background_clutter"])
            self.assertEqual(cluttered["label"]["background_clutter"], {"id": "test/noise", "licence": "CC0 (test)"})
            # The auto-exposure meters what the clutter adds: its gain and the noise it lifts may move.
            exposure = {"auto_exposure", "shot", "read"}
            strip = lambda label: {**{k: v for k, v in label.items() if k != "background_clutter"},  # noqa: E731
                                   "sensor": {k: v for k, v in label["sensor"].items() if k not in exposure}}
            self.assertEqual(json.dumps(strip(plain["label"]), sort_keys=True),
                             json.dumps(strip(cluttered["label"]), sort_keys=True))
            changed += int(not np.array_equal(plain["image"], cluttered["image"]))
        self.assertGreaterEqual(changed, 5, "a billboard or mural is in view in (nearly) every frame")
        for split in ("val", "test"):
            for i in range(4):
                s = scene.render_sample(generate.sample_seed(0, split, i), split, opts[1.0])
                self.assertIsNone(s["label"]["background_clutter"], split)
        self.assertEqual(backgrounds.clutter_for("val"), [])

    def test_the_largest_jpeg_of_an_edj_archive_is_read(self):
        image = backgrounds.read_edj_photo(self.edj)
        self.assertEqual(image.shape, (96, 128, 3))
        with open(self.edj, "wb") as f:
            f.write(b"no photo in here")
        self.assertIsNone(backgrounds.read_edj_photo(self.edj))
        backgrounds.CLUTTER = [("test/broken", self.edj, "test")]
        with self.assertRaisesRegex(FileNotFoundError, "URGR_DEPS_SYNTH"):
            backgrounds.clutter_texture(backgrounds.CLUTTER[0])

    def test_far_texture_is_read_from_a_coarser_level(self):
        pyramid = backgrounds.clutter_texture(backgrounds.CLUTTER[0])
        self.assertEqual(pyramid[0].shape, (96, 128, 3))
        x = np.arange(0, 128, 1.0)
        y = np.full_like(x, 40.0)
        near = backgrounds.sample_texture(pyramid, x, y, 1.0)
        far = backgrounds.sample_texture(pyramid, x, y, 8.0)
        # Level 0 is the texture itself (linear RGB); level 3 averages 8 x 8 texels, so much less spread.
        np.testing.assert_allclose(near[10], pyramid[0][40, 10], atol=1e-5)
        self.assertLess(float(far.std()), 0.5 * float(near.std()))
        # Mirror tiling: one texture width on, the row reads backwards.
        np.testing.assert_allclose(backgrounds.sample_texture(pyramid, 2 * 128 - x[:100], y[:100], 1.0), near[:100],
                                   atol=1e-4)

    def test_bad_fractions_are_refused(self):
        with self.assertRaisesRegex(ValueError, "clutter_fraction"):
            scene.Options(clutter_fraction=1.5)


class CliTest(unittest.TestCase):
    def test_resume_skips_finished_samples_and_workers_do_not_change_images(self):
        with tempfile.TemporaryDirectory() as d1, tempfile.TemporaryDirectory() as d2:
            base = ["--seed", "4", "--split", "train", "--hr-size", "64", "--distance-max", "12"]
            rc, r = _run_cli(["--out", d1, "--count", "2", "--workers", "1"] + base)
            self.assertEqual((rc, r["made"]), (0, 2))
            # A torn last line (crash mid-append) must be dropped and that sample redone.
            with open(os.path.join(d1, "labels.jsonl"), "a") as f:
                f.write('{"image": "images/trunc')
            rc, r = _run_cli(["--out", d1, "--count", "3", "--workers", "1"] + base)
            self.assertEqual((rc, r["made"], r["skipped"]), (0, 1, 2))
            rc, r = _run_cli(["--out", d2, "--count", "3", "--workers", "2"] + base)
            self.assertEqual((rc, r["made"]), (0, 3))
            with open(os.path.join(d1, "labels.jsonl")) as f:
                labels = [json.loads(line) for line in f]
            self.assertEqual(sorted(x["index"] for x in labels), [0, 1, 2])
            for x in labels:
                for key in ("image", "hr_image"):
                    with open(os.path.join(d1, x[key]), "rb") as f1, open(os.path.join(d2, x[key]), "rb") as f2:
                        self.assertEqual(f1.read(), f2.read(), x[key])
            self.assertFalse([n for n in os.listdir(os.path.join(d1, "images")) if ".tmp" in n])

    def test_add_hand_boxes_restores_the_generated_boxes(self):
        with tempfile.TemporaryDirectory() as d:
            rc, _ = _run_cli(["--out", d, "--count", "2", "--workers", "1", "--seed", "5", "--split", "val",
                              "--hr-size", "0", "--distance-max", "12"])
            self.assertEqual(rc, 0)
            labels = os.path.join(d, "labels.jsonl")
            with open(labels) as f:
                made = [json.loads(line) for line in f]
            with open(labels, "w") as f:
                for x in made:
                    f.write(json.dumps({k: v for k, v in x.items() if k != "hand_box"}) + "\n")
            with contextlib.redirect_stdout(io.StringIO()):
                add_hand_boxes.main(["--data", d])
            with open(labels) as f:
                restored = [json.loads(line) for line in f]
            self.assertEqual([x["hand_box"] for x in restored], [x["hand_box"] for x in made])
            os.remove(os.path.join(d, "generator.json"))
            with self.assertRaises(SystemExit) as missing:
                add_hand_boxes.main(["--data", d])
            self.assertIn("generator.json", str(missing.exception))

    def test_resuming_with_other_options_is_refused(self):
        with tempfile.TemporaryDirectory() as d:
            base = ["--out", d, "--count", "1", "--seed", "2", "--hr-size", "0", "--workers", "1"]
            self.assertEqual(_run_cli(base)[0], 0)
            err = io.StringIO()
            with contextlib.redirect_stderr(err), self.assertRaises(SystemExit) as cm:
                generate.main(base + ["--edge-case", "gloves"])
            self.assertIn("other options", str(cm.exception))
            self.assertIn('force_edge: made [], asked ["gloves"]', str(cm.exception))
            # A folder of the latest figure (the default) does not take figure 1, and says which.
            with contextlib.redirect_stderr(err), self.assertRaises(SystemExit) as cm:
                generate.main(base + ["--figure", "1"])
            self.assertIn("figure: made %d, asked 1" % scene.FIGURE_LATEST, str(cm.exception))
            # Clutter renders another train split; --clutter-fraction 0 is the folder as it was made.
            with contextlib.redirect_stderr(err), self.assertRaises(SystemExit):
                generate.main(base + ["--clutter-fraction", "0.5"])
            self.assertEqual(_run_cli(base + ["--clutter-fraction", "0"])[0], 0)
            self.assertEqual(_run_cli(base + ["--seed", "3"])[0], 0)  # another seed is another dataset

    def test_a_second_generator_on_the_same_folder_is_refused(self):
        import fcntl
        with tempfile.TemporaryDirectory() as d:
            base = ["--out", d, "--count", "1", "--seed", "2", "--hr-size", "0", "--workers", "1"]
            with open(os.path.join(d, ".generate.lock"), "a") as held:  # as a generator still running would
                fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
                with self.assertRaises(SystemExit) as cm:
                    generate.main(base)
                self.assertIn("another generator is writing to", str(cm.exception))
            self.assertFalse(os.path.exists(os.path.join(d, "labels.jsonl")))
            self.assertEqual(_run_cli(base)[0], 0)  # once it has ended, the folder is free again
            self.assertEqual(_run_cli(base)[0], 0)  # and free after each run

    def test_bad_arguments_exit_with_a_message(self):
        err = io.StringIO()
        with contextlib.redirect_stderr(err), self.assertRaises(SystemExit):
            generate.main(["--out", "/tmp/x", "--count", "1", "--edge-p", "gloves=1.5"])
        self.assertIn("gloves", err.getvalue())


class MakeClipBystandersTest(unittest.TestCase):
    """make_clip.py --bystanders: people nearer than the user join every scene, the user's own stream
    of poses and noise stays that of the clip without them."""

    def clip(self, out, *extra):
        from training.synth import make_clip
        with contextlib.redirect_stdout(io.StringIO()):
            make_clip.main(["--out", out, "--distances", "4", "--hold", "1", "--pause", "1", *extra])
        with open(os.path.join(out, "labels.jsonl")) as f:
            labels = [json.loads(line) for line in f]
        frames = [cv2.imread(os.path.join(out, r["image"])) for r in labels]
        return labels, frames

    def test_bystanders_join_the_scene_and_leave_the_users_labels(self):
        with tempfile.TemporaryDirectory() as tmp:
            plain, plain_frames = self.clip(os.path.join(tmp, "plain"))
            crowd, crowd_frames = self.clip(os.path.join(tmp, "crowd"), "--bystanders", "2")
            again, again_frames = self.clip(os.path.join(tmp, "again"), "--bystanders", "2")
        self.assertEqual(len(plain), 11)
        self.assertNotIn("bystanders", plain[0])
        self.assertEqual([r["bystanders"] for r in crowd], [2] * len(crowd))
        key = ("gesture", "arm", "distance_m", "camera", "background")
        self.assertEqual([[r[k] for k in key] for r in plain], [[r[k] for k in key] for r in crowd])
        for a, b in zip(plain_frames, crowd_frames):
            # The bystanders add people: many pixels change, well beyond the user's box.
            self.assertGreater(int(np.count_nonzero(np.abs(a.astype(int) - b.astype(int)).max(axis=2) > 40)), 2000)
        self.assertEqual(crowd, again)
        for a, b in zip(crowd_frames, again_frames):
            self.assertTrue(np.array_equal(a, b), "one seed, one clip")

    def test_more_than_three_bystanders_are_refused(self):
        from training.synth import make_clip
        with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stderr(io.StringIO()), \
                self.assertRaises(SystemExit):
            make_clip.main(["--out", tmp, "--bystanders", "4"])


if __name__ == "__main__":
    unittest.main()


class MakeClipOnsetTest(unittest.TestCase):
    """make_clip.py --onset: the arm rises into each gesture and falls out of it; only the arm moves."""

    def test_the_arm_rises_and_falls_and_nothing_else_changes(self):
        from training.synth import make_clip
        with tempfile.TemporaryDirectory() as tmp:
            def clip(name, *extra):
                out = os.path.join(tmp, name)
                with contextlib.redirect_stdout(io.StringIO()):
                    make_clip.main(["--out", out, "--distances", "4", "--hold", "6", "--pause", "1", *extra])
                with open(os.path.join(out, "labels.jsonl")) as f:
                    labels = [json.loads(line) for line in f]
                return labels, [cv2.imread(os.path.join(out, r["image"])).astype(int) for r in labels]
            cut, cut_frames = clip("cut")
            rise, rise_frames = clip("rise", "--onset", "2")
        self.assertEqual([r["gesture"] for r in cut], [r["gesture"] for r in rise])
        self.assertNotIn("onset", cut[0])
        first = [r.get("onset") for r in rise[:8]]  # a pause frame, then the first gesture's six
        self.assertEqual(first, [0.0, 0.333, 0.667, 1.0, 1.0, 0.667, 0.333, 0.0])
        for r, a, b in zip(rise, rise_frames, cut_frames):
            changed = int(np.count_nonzero(np.abs(a - b).max(axis=2) > 40))
            if r["gesture"] == "none":
                self.assertEqual(changed, 0, "the pauses are those of the clip without onsets")
            elif r["onset"] < 1.0:
                self.assertGreater(changed, 20, "a rising arm is not yet where the held one is")
            else:
                self.assertLess(changed, 20, "held: the same pose as the clip without onsets")
        with self.assertRaises(SystemExit):
            with contextlib.redirect_stderr(io.StringIO()):
                make_clip.main(["--out", os.path.join(tmp, "bad"), "--hold", "4", "--onset", "3"])


class GesturePairDifferenceTest(unittest.TestCase):
    """training/tools/gesture_pair_difference.py: one seed is one scene whatever the gesture, so the
    pixels it counts are the gesture's alone."""

    def run_tool(self, gestures):
        from training.tools import gesture_pair_difference
        with tempfile.TemporaryDirectory() as tmp:
            out = os.path.join(tmp, "pairs.json")
            with contextlib.redirect_stdout(io.StringIO()):
                gesture_pair_difference.main(["--gestures", gestures, "--distances", "3", "--pairs", "2",
                                              "--out-json", out])
            with open(out) as f:
                return json.load(f)["rows"][0]

    def test_a_gesture_against_itself_differs_nowhere_and_thumbs_up_against_down_near_by_does(self):
        same = self.run_tool("thumbs_up,thumbs_up")
        self.assertEqual((same["pairs"], same["no_difference_share"], same["differing_px_median"]), (2, 1.0, 0.0))
        pair = self.run_tool("thumbs_up,thumbs_down")
        self.assertEqual(pair["no_difference_share"], 0.0)
        self.assertGreater(pair["differing_px_median"], 100)  # 3 m: ~1000 px (models/README.md)
