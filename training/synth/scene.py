"""One labelled sample: a gesturing person in a backdrop seen by a 640x480 webcam, plus the zoomed pair.

render_sample(seed, split, options) is a pure function of its arguments (all randomness comes from
numpy Generators seeded from `seed`), which is what makes the dataset reproducible and resumable.
"""
import collections
import math

import cv2
import numpy as np

from . import backgrounds as bgs
from . import body as B
from . import render as R
from . import sensor
from .camera import Camera

WIDTH, HEIGHT = 640, 480
CROP_A = 6.5  # crop rule: extend the person box by diag / a on every side (the paper's rule)

EDGE_CASES = ("gloves", "occluder", "bystanders", "passer", "sitting", "both_arms_up", "poor_light",
              "multi_gesturers")
# Default per-sample probabilities: edge cases mixed into ordinary training data at a low rate.
DEFAULT_EDGE_P = {"gloves": 0.08, "occluder": 0.12, "bystanders": 0.12, "passer": 0.05, "sitting": 0.05,
                  "both_arms_up": 0.05, "poor_light": 0.08, "multi_gesturers": 0.03}


# The renders' versions: 1, the renders the shipped models were trained and measured on; 2 adds the
# figure's ambient occlusion, cloth that stands off the limbs and other arm placements for a share of
# the gestures (synth/README.md, "Realism"); 3 adds the webcam's auto-exposure, feet only on the
# photos' standable ground (backgrounds.GROUND_OUTLINES) and a clothed adult's girth (body.BULK).
# A seed places the same scene and person in 1 and 2; only the figure's shape, shading and, for the
# gestures given another placement, the gesturing arm differ. 3 renders 2's scenes and people,
# exposed as a webcam would and a little broader, save where an outline moves or refuses the user's
# spot.
FIGURES = (1, 2, 3)
FIGURE_LATEST = 3
FigureStyle = collections.namedtuple(
    "FigureStyle", "cloth_looseness ambient_occlusion arm_variety auto_exposure ground_outline bulk")


def figure_style(figure):
    """The FigureStyle of a version: sleeves' and trousers' radius over the limb's, whether the figure
    is shaded with its ambient occlusion, the share of gestures in another arm placement, whether the
    frame is auto-exposed (auto_exposure_gain), whether feet stand inside the photos' ground outlines,
    the body's girth over figure 1's (body.BULK)."""
    if figure not in FIGURES:
        raise ValueError("figure must be one of %s, got %r" % (", ".join(map(str, FIGURES)), figure))
    if figure == 1:
        return FigureStyle(1.0, False, 0.0, False, False, 1.0)
    latest = figure >= 3
    return FigureStyle(B.CLOTH_LOOSENESS, True, B.ARM_VARIETY, latest, latest, B.BULK if latest else 1.0)


# The webcam's auto-exposure (figure 3 on): the meter's target, linear luminance of the centre-weighted
# mean (an 18 % grey card reads 0.18; webcams aim a little lower), and the gain's range. A dark scene
# is lifted by at most 4x: the first 2x from a longer exposure (what a 30 Hz frame has room for), the
# rest analog gain, which lifts the sensor's noise with the signal; a bright one is dimmed to 0.4x.
# Poor light is a scene too dark for the exposure to reach: it is not lifted here.
AE_TARGET = (0.10, 0.18)
AE_GAIN = (0.4, 4.0)


def auto_exposure_gain(frame_srgb, rng, poor_light):
    """The gain a webcam's auto-exposure gives the composed sRGB frame (linear light)."""
    small = cv2.resize(frame_srgb, (32, 24), interpolation=cv2.INTER_AREA)
    lum = R.srgb_to_lin(np.clip(small, 0, 1)) @ np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)
    yy, xx = np.mgrid[0:24, 0:32].astype(np.float32)
    weight = np.exp(-(((xx - 15.5) / 11.0) ** 2 + ((yy - 11.5) / 8.0) ** 2))  # centre-weighted metering
    meter = float((lum * weight).sum() / weight.sum())
    gain = float(np.clip(rng.uniform(*AE_TARGET) / max(meter, 1e-4), *AE_GAIN))
    return min(gain, 1.0) if poor_light else gain


def exposed(frame_srgb, gain):
    """The sRGB frame with its linear light scaled by gain (clipped as a sensor saturates)."""
    return R.lin_to_srgb(np.clip(R.srgb_to_lin(np.clip(frame_srgb, 0, 1)) * gain, 0, 1)).astype(np.float32)


class Options:
    def __init__(self, distance_min=2.0, distance_max=28.0, hr_size=256, edge_p=None, force_edge=(),
                 gesture=None, arm=None, photo_fraction=0.55, clutter_fraction=bgs.CLUTTER_FRACTION,
                 figure=FIGURE_LATEST):
        if not 0.5 <= distance_min <= distance_max <= 60:
            raise ValueError("distance range [%s, %s] m is not valid (need 0.5 <= min <= max <= 60)"
                             % (distance_min, distance_max))
        for e in force_edge:
            if e not in EDGE_CASES:
                raise ValueError("unknown edge case %r (known: %s)" % (e, ", ".join(EDGE_CASES)))
        if gesture is not None and gesture not in B.GESTURES:
            raise ValueError("unknown gesture %r (known: %s)" % (gesture, ", ".join(B.GESTURES)))
        if arm not in (None, "left", "right"):
            raise ValueError("arm must be left, right or unset, got %r" % arm)
        self.distance_min, self.distance_max = float(distance_min), float(distance_max)
        self.hr_size = int(hr_size)
        self.edge_p = dict(DEFAULT_EDGE_P if edge_p is None else edge_p)
        self.force_edge = tuple(force_edge)
        self.gesture, self.arm = gesture, arm
        self.photo_fraction = float(photo_fraction)
        if not 0.0 <= clutter_fraction <= 1.0:
            raise ValueError("clutter_fraction must be in [0, 1], got %r" % clutter_fraction)
        self.clutter_fraction = float(clutter_fraction)
        figure_style(figure)  # validates
        self.figure = int(figure)

    def describe(self):
        out = {"distance_min": self.distance_min, "distance_max": self.distance_max, "hr_size": self.hr_size,
               "edge_p": self.edge_p, "force_edge": list(self.force_edge), "gesture": self.gesture,
               "arm": self.arm, "photo_fraction": self.photo_fraction}
        if self.clutter_fraction:  # without clutter the images are those of before the option: folders resume
            out["clutter_fraction"] = self.clutter_fraction
        if self.figure != 1:  # likewise figure 1: the folders made before there were versions
            out["figure"] = self.figure
        return out


def _rotz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _pitch_range(h, d, vfov_half, stature=1.9):
    """Camera pitch keeping a person at distance d from head to feet in view when possible: a low
    robot camera looks up at people close by, a level one suffices far away."""
    lo, hi = -0.06, 0.16
    need_head = math.atan2(stature - h, d) - vfov_half + 0.06
    need_feet = vfov_half - math.atan2(h, d) - 0.03
    lo = max(lo, min(need_head, 0.42))
    hi = min(max(hi, lo + 0.02), max(need_feet, lo + 0.02), 0.45)
    return lo, max(hi, lo + 0.01)


class _Ctx:
    """Per-process cache of decoded photos (a worker decodes each photo once)."""
    photos = bgs.PhotoCache()


def _person_figure(rng, gesture, arm, pos, face_yaw, edge, extra_walk=False, figure=FIGURE_LATEST,
                   placement_rng=None):
    """The figure, what sample_pose names its pose (none's everyday pose; a gesture's arm placement
    where placement_rng is given and the figure has them, else None) and its Body."""
    body = B.Body(rng, gloves=edge.get("gloves", False))
    style = figure_style(figure)
    pose, none_pose = B.sample_pose(rng, gesture, arm, both_arms_up=edge.get("both_arms_up", False),
                                    sitting=edge.get("sitting", False), walking=extra_walk,
                                    placement_rng=placement_rng if style.arm_variety > 0 else None,
                                    arm_variety=style.arm_variety)
    joints = {}
    prims = B.build_figure(body, pose, rng, joints, cloth_looseness=style.cloth_looseness, bulk=style.bulk)
    yaw = face_yaw
    if none_pose == "waving_other":
        yaw += rng.choice([-1, 1]) * rng.uniform(0.5, 1.3)
    fig = R.Figure(prims, body.mats, _rotz(yaw), np.array([pos[0], pos[1], 0.0]))
    fig.joints = {name: fig.R @ p + fig.T for name, p in joints.items()}  # world frame
    return fig, none_pose, body


def _facing_camera(x, y):
    return math.atan2(x, -y)


def _occluder(rng, target_pos, d, cam):
    """A box, pole, bush or railing between the camera and the target, covering part of it."""
    do = rng.uniform(0.35, 0.85) * d
    lateral = rng.uniform(-0.6, 0.6)
    az = math.atan2(target_pos[0], target_pos[1])
    cx, cy = do * math.sin(az) + lateral * math.cos(az), do * math.cos(az) - lateral * math.sin(az)
    kind = rng.choice(["box", "bush", "pole", "railing"])
    col = np.clip(rng.uniform(0.1, 0.8) * rng.uniform(0.7, 1.3, 3), 0, 1)
    mats = [{"albedo": col, "albedo2": col * 0.7, "pattern": "noise", "spec": 0.05, "scale": 10.0,
             "phase": rng.uniform(0, 6, 8).tolist(), "noise": 0.15}]
    prims = []
    if kind == "box":
        h = rng.uniform(0.5, 1.3)
        prims.append(B.boxp([0, 0, h / 2], np.eye(3), [rng.uniform(0.3, 1.2), rng.uniform(0.2, 0.6), h / 2], 0))
    elif kind == "bush":
        mats[0]["albedo"] = np.clip(np.array([0.18, 0.32, 0.1]) * rng.uniform(0.6, 1.4, 3), 0, 1)
        for _ in range(int(rng.integers(3, 7))):
            r = rng.uniform(0.25, 0.5)
            prims.append(B.ell([rng.uniform(-0.6, 0.6), rng.uniform(-0.2, 0.2), r * rng.uniform(0.8, 1.8)],
                               np.eye(3), [r, r, r * 0.9], 0))
    elif kind == "pole":
        h = rng.uniform(1.5, 3.5)
        r = rng.uniform(0.04, 0.15)
        prims.append(B.cone([0, 0, 0], [0, 0, h], r, r * 0.9, 0))
    else:
        h = rng.uniform(0.8, 1.1)
        wdt = rng.uniform(1.0, 3.0)
        prims.append(B.cone([-wdt, 0, h], [wdt, 0, h], 0.03, 0.03, 0))
        prims.append(B.cone([-wdt, 0, h * 0.5], [wdt, 0, h * 0.5], 0.025, 0.025, 0))
        for x in np.linspace(-wdt, wdt, int(wdt * 2) + 2):
            prims.append(B.cone([x, 0, 0], [x, 0, h], 0.03, 0.03, 0))
    return R.Figure(prims, mats, _rotz(rng.uniform(-0.5, 0.5) + az), np.array([cx, cy, 0.0])), kind


def _light(rng, stats, indoor, poor):
    sky_lin, ground_lin, mean_lin = stats
    key = float(np.clip(mean_lin, 0.04, 0.45))
    if poor:
        key *= float(rng.uniform(0.03, 0.1))
    tint = sky_lin / max(float(np.mean(sky_lin)), 1e-4)
    tint = np.clip(tint, 0.6, 1.5)
    if indoor:
        direction = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(2, 4)])
        sun = key * rng.uniform(0.6, 1.6) * np.clip(np.array([1.0, 0.95, 0.85]) * rng.uniform(0.9, 1.1, 3), 0, 2)
        sky = key * rng.uniform(0.9, 1.5) * tint
    else:
        el = rng.uniform(0.2, 1.2)
        az = rng.uniform(-math.pi, math.pi)
        direction = np.array([math.cos(el) * math.sin(az), math.cos(el) * math.cos(az), math.sin(el)])
        overcast = rng.random() < 0.35
        sun = key * (rng.uniform(0.2, 0.6) if overcast else rng.uniform(1.2, 3.0)) * np.array([1.0, 0.96, 0.88])
        sky = key * rng.uniform(0.8, 1.3) * (1.5 if overcast else 1.0) * tint
    ground = np.clip(ground_lin / max(float(np.mean(ground_lin)), 1e-4), 0.5, 1.6) * key * rng.uniform(0.3, 0.7)
    return R.Light(direction, sun, sky, ground)


def _compose(bg, layers, cam_w, cam_h):
    """Back-to-front compositing of figure layers (premultiplied linear rgb, coverage, rect, coverage
    without furniture) over an sRGB backdrop.  Returns the image and each layer's visible person
    coverage (after nearer layers)."""
    img = bg.copy()
    covs = []
    for rgb, cov, (x0, y0, x1, y1), body_cov in layers:
        c = cov[..., None]
        col = R.lin_to_srgb(rgb / np.maximum(c, 1e-6))
        img[y0:y1, x0:x1] = img[y0:y1, x0:x1] * (1 - c) + col * c
        full = np.zeros((cam_h, cam_w), dtype=np.float32)
        full[y0:y1, x0:x1] = cov
        covs = [v * (1 - full) for v in covs]
        full_body = np.zeros((cam_h, cam_w), dtype=np.float32)
        full_body[y0:y1, x0:x1] = body_cov
        covs.append(full_body)
    return img, covs


def _box_of(cov, thr=0.3):
    ys, xs = np.nonzero(cov > thr)
    if len(xs) == 0:
        return None
    return [int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1)]


def crop_rect(box, width, height, a=CROP_A):
    """The paper's crop rule in its integer form (as the C++ core and training/urgr_train/crop.py
    apply it): margin m = diag / a; x0 = floor(x - m), x1 = ceil(x + w + m), clamped to the frame.
    The zoomed pair covers exactly this rectangle, so it aligns pixel for pixel with the webcam crop."""
    x, y, w, h = box
    m = math.hypot(w, h) / a
    x0, y0 = max(0, math.floor(x - m)), max(0, math.floor(y - m))
    x1, y1 = min(width, math.ceil(x + w + m)), min(height, math.ceil(y + h + m))
    return x0, y0, x1 - x0, y1 - y0


def _apply_shadows(img, cam, figs, light, ground_row, strength, ao_strength):
    for direction, k, blur, max_z in ((light.direction, strength, 1.2, None),
                                      (np.array([0.0, 0.0, 1.0]), ao_strength, 3.0, 0.6)):
        if k <= 0.01:
            continue
        mask, rect = R.ground_shadow(figs, cam, direction, max_z=max_z)
        if mask is None:
            continue
        x0, y0, x1, y1 = rect
        pad = int(3 * blur * max(1.0, cam.fx / 500.0)) + 1
        X0, Y0 = max(0, x0 - pad), max(0, y0 - pad)
        X1, Y1 = min(cam.width, x1 + pad), min(cam.height, y1 + pad)
        m = np.zeros((Y1 - Y0, X1 - X0), dtype=np.float32)
        m[y0 - Y0:y1 - Y0, x0 - X0:x1 - X0] = mask
        m = cv2.GaussianBlur(m, (0, 0), blur * max(1.0, cam.fx / 500.0 * 0.5))
        if ground_row is not None:
            rows = np.arange(Y0, Y1, dtype=np.float32)[:, None]
            m = m * np.clip(rows - ground_row + 1, 0, 1)
        img[Y0:Y1, X0:X1] *= (1 - k * m)[..., None]


def draw_view(view_cam, bg_img, ground_v, target, others, light, shadow_k, ao_k, figure=FIGURE_LATEST):
    """The target and the other objects ((figure, role) pairs) with their ground shadows over a
    backdrop image.  Returns the sRGB image, the target's visible person coverage and its amodal
    coverage (both None when the target is off-screen), and the visible boxes of the other people."""
    img = bg_img.copy()
    casters = [target] + [f for f, _ in others]
    _apply_shadows(img, view_cam, casters, light, ground_v, shadow_k, ao_k)
    figs = [target] + [f for f, _ in others]
    order = sorted(range(len(figs)), key=lambda i: -figs[i].distance_from(view_cam))
    layers, ids = [], []
    occlusion = figure_style(figure).ambient_occlusion
    for i in order:
        out = R.render_figure(figs[i], view_cam, light, 1.0, occlusion=occlusion)
        if out is not None:
            layers.append(out)
            ids.append(i)
    img, covs = _compose(img, layers, view_cam.width, view_cam.height)
    people = [b for b in (_box_of(covs[k]) for k, i in enumerate(ids)
                          if i > 0 and others[i - 1][1] in ("bystander", "passer")) if b is not None]
    if 0 not in ids:
        return img, None, None, people
    _, _, (x0, y0, x1, y1), body_cov = layers[ids.index(0)]
    amodal = np.zeros((view_cam.height, view_cam.width), dtype=np.float32)
    amodal[y0:y1, x0:x1] = body_cov
    return img, covs[ids.index(0)], amodal, people


def hand_box(fig, right, cam):
    """[x, y, w, h] in frame pixels (float, not clamped, amodal: occluders ignored) of the right or left
    hand of `fig`: the projected bounds of its hand and finger primitives, assigned to a side by their
    body-frame x (+x is the figure's right)."""
    corners = []
    for p in fig.prims:
        if p.part not in (B.PART_HAND, B.PART_FINGER):
            continue
        lo, hi = p.aabb()
        on_right = (fig.R.T @ (0.5 * (lo + hi) - fig.T))[0] > 0
        if on_right == right:
            corners += [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    if not corners:
        raise RuntimeError("hand_box: the figure has no %s hand primitives" % ("right" if right else "left"))
    uv = cam.project_world(np.array(corners))
    (u0, v0), (u1, v1) = uv.min(0), uv.max(0)
    return [round(float(u0), 2), round(float(v0), 2), round(float(u1 - u0), 2), round(float(v1 - v0), 2)]


def hand_visibility(visible, amodal, hand, width=WIDTH, height=HEIGHT):
    """How much of the gesturing hand a camera can see, 0-1: the share of the hand box (pixel-aligned,
    `hand` is [x, y, w, h]) inside the frame, times the share of the target's own coverage there that
    nothing nearer covers (`visible` / `amodal`, draw_view's coverages). 1: the box is in the frame and
    no passer-by, occluder or bystander is in front of it; 0: hidden by them or outside the frame.
    hand_box is amodal (where the hand is, seen or not), so this says when a hand crop cannot show the
    gesture. The target's own body in front of its hand is not counted (both coverages include it)."""
    x0, y0 = math.floor(hand[0]), math.floor(hand[1])
    x1, y1 = math.ceil(hand[0] + hand[2]), math.ceil(hand[1] + hand[3])
    area = max(1, (x1 - x0) * (y1 - y0))
    cx0, cy0, cx1, cy1 = max(0, x0), max(0, y0), min(width, x1), min(height, y1)
    if cx1 <= cx0 or cy1 <= cy0:
        return 0.0
    own = float(amodal[cy0:cy1, cx0:cx1].sum())
    if own <= 0.0:
        return 0.0
    seen = min(1.0, float(visible[cy0:cy1, cx0:cx1].sum()) / own)
    return round((cx1 - cx0) * (cy1 - cy0) / area * seen, 3)


def _stand_inside_outline(bd, cam, u, d, margin=10.0, min_span=40.0):
    """(position, azimuth) of a user d metres away whose feet stand inside the photo's ground outline,
    the image column as near u as the outline allows (inside the frame's middle 80 %, margin pixels in
    from the outline's sides, on a stretch at least min_span wide), or (None, None) where that row has
    no such stretch."""
    for _ in range(3):  # the feet's row moves a little with the column: settle both
        az = math.atan2(u - cam.cx, cam.fx)
        pos = (d * math.sin(az), d * math.cos(az))
        feet_v = cam.project_world([pos[0], pos[1], 0.0])[1]
        spans = [(max(a + margin, 0.1 * WIDTH), min(b - margin, 0.9 * WIDTH))
                 for a, b in bd.standable_spans(feet_v) if b - a >= min_span]
        spans = [(a, b) for a, b in spans if b >= a]  # what is left inside the frame's middle
        if not spans:
            return None, None
        a, b = min(spans, key=lambda ab: 0.0 if ab[0] <= u <= ab[1] else min(abs(u - ab[0]), abs(u - ab[1])))
        if a <= u <= b:
            return pos, az
        u = float(np.clip(u, a, b))
    return None, None


def render_sample(seed, split, opts, hand_box_only=False):
    """Returns {"image": uint8 RGB 480x640x3, "hr_image": uint8 RGB or None, "label": dict}.
    hand_box_only: stop once the target figure is posed and return {"hand_box": ...} (the label's
    value, None for NONE) without rendering: adds hand boxes to records generated before the label
    had them (add_hand_boxes.py)."""
    if split not in bgs.SPLITS:
        raise ValueError("split must be one of %s, got %r" % (bgs.SPLITS, split))
    rng = np.random.default_rng(seed)
    style = figure_style(opts.figure)
    gesture = opts.gesture or B.GESTURES[int(rng.integers(0, len(B.GESTURES)))]
    arm = opts.arm or ("right" if rng.random() < 0.5 else "left")
    edge = {e: (e in opts.force_edge) or (rng.random() < opts.edge_p.get(e, 0.0)) for e in EDGE_CASES}
    d = float(rng.uniform(opts.distance_min, opts.distance_max))
    fov = float(rng.uniform(55, 75))
    cam_h = float(rng.uniform(0.3, 1.8))
    fx = (WIDTH / 2.0) / math.tan(math.radians(fov) / 2)
    cx, cy = WIDTH / 2 + rng.normal(0, 4), HEIGHT / 2 + rng.normal(0, 4)
    vfov_half = math.atan2(HEIGHT / 2, fx)
    prange = _pitch_range(cam_h, d, vfov_half)
    u_target = float(rng.uniform(0.18, 0.82)) * WIDTH

    backdrop = None
    photos = [p for p in bgs.photos_for(split) if p[6] >= d + 0.5]
    if photos and rng.random() < opts.photo_fraction:
        for _ in range(4):
            entry = photos[int(rng.integers(0, len(photos)))]
            bd = bgs.PhotoBackdrop(entry, _Ctx.photos.get(entry[1]), rng, WIDTH, HEIGHT, fx, cy, prange,
                                   ground_outline=style.ground_outline)
            cam = Camera(fx, fx, cx, cy, WIDTH, HEIGHT, cam_h, bd.pitch)
            ux0, ux1 = bd.usable_x()
            u = float(np.clip(u_target, max(ux0, 0.1 * WIDTH), min(ux1, 0.9 * WIDTH)))
            az = math.atan2(u - cx, fx)
            pos = (d * math.sin(az), d * math.cos(az))
            feet_v = cam.project_world([pos[0], pos[1], 0.0])[1]
            if bd.outline is not None:
                pos, az = _stand_inside_outline(bd, cam, u, d)
                if pos is not None:
                    backdrop = bd
                    break
                continue
            _, ground_v = bd.ground_rows()
            if feet_v >= ground_v and ux1 - ux0 > 40:
                backdrop = bd
                break
    if backdrop is None:
        residues = [r for r in range(20) if bgs.procedural_split(r) == split]
        proc_id = int(rng.integers(0, 50000)) * 20 + residues[int(rng.integers(0, len(residues)))]
        backdrop = bgs.ProceduralBackdrop(proc_id, d, opts.clutter_fraction)
        pitch = float(rng.uniform(*prange))
        cam = Camera(fx, fx, cx, cy, WIDTH, HEIGHT, cam_h, pitch, float(rng.normal(0, 0.015)))
        az = math.atan2(u_target - cx, fx)
        pos = (d * math.sin(az), d * math.cos(az))
        if backdrop.indoor:
            # Keep the person inside the room.
            lim = backdrop.half_w - 0.6
            pos = (float(np.clip(pos[0], backdrop.x_shift - lim, backdrop.x_shift + lim)), pos[1])
            d = float(math.hypot(*pos))
    is_photo = isinstance(backdrop, bgs.PhotoBackdrop)
    ground_row = backdrop.ground_rows()[1] if is_photo else None

    light = _light(rng, backdrop.stats(), backdrop.indoor, edge["poor_light"])
    face = _facing_camera(*pos) + float(rng.normal(0, 0.3))
    target, pose_name, body = _person_figure(rng, gesture, arm, pos, face, edge, figure=opts.figure,
                                             placement_rng=np.random.default_rng([seed, 5]))
    none_pose = pose_name if gesture == "none" else None
    arm_placement = None if gesture == "none" else pose_name
    # The gesturing hand (training can learn where to look; docs/EXPERIMENTS.md section 1).
    gesture_hand = None if gesture == "none" else hand_box(target, arm == "right", cam)
    if hand_box_only:
        return {"hand_box": gesture_hand}

    others = []  # (figure, role)
    if edge["bystanders"] or edge["multi_gesturers"]:
        for _ in range(int(rng.integers(1, 3))):
            db = float(np.clip(d + rng.uniform(-6, 8), 2.5, max(d + 8, 4)))
            ab = az + rng.choice([-1, 1]) * rng.uniform(0.08, 0.45)
            pb = (db * math.sin(ab), db * math.cos(ab))
            g = gesture if edge["multi_gesturers"] else "none"
            f, _, _ = _person_figure(rng, g, "right" if rng.random() < 0.5 else "left", pb,
                                     _facing_camera(*pb) + rng.normal(0, 0.8), {},
                                     extra_walk=rng.random() < 0.3, figure=opts.figure)
            others.append((f, "bystander"))
    if edge["passer"] and d > 3.5:
        dp = float(rng.uniform(1.5, min(d - 1.5, 8)))
        ap = az + rng.uniform(-0.06, 0.06)
        pp = (dp * math.sin(ap), dp * math.cos(ap))
        f, _, _ = _person_figure(rng, "none", "right", pp, ap + math.pi / 2 * rng.choice([-1, 1]), {},
                                 extra_walk=True, figure=opts.figure)
        others.append((f, "passer"))
    occ_kind = None
    if edge["occluder"] and d > 3.0:
        f, occ_kind = _occluder(rng, pos, d, cam)
        others.append((f, "occluder"))

    params = sensor.sample_params(rng, edge["poor_light"])
    sun_share = float(np.mean(light.sun) / (np.mean(light.sun) + np.mean(light.sky) + 1e-6))
    shadow_k = float(np.clip(sun_share * rng.uniform(0.7, 1.0), 0.1, 0.75))
    ao_k = float(rng.uniform(0.25, 0.45))

    def draw(view_cam, bg_img, ground_v):
        return draw_view(view_cam, bg_img, ground_v, target, others, light, shadow_k, ao_k, opts.figure)

    bg = backdrop.render(0, 0, WIDTH, HEIGHT, WIDTH, HEIGHT) if is_photo else backdrop.render(cam, light)
    photo_dim = float(rng.uniform(0.05, 0.2)) if (is_photo and edge["poor_light"]) else 1.0
    bg = bg * photo_dim
    frame, vis, amodal, other_boxes = draw(cam, bg, ground_row)
    box = _box_of(vis) if vis is not None else None
    full_box = _box_of(amodal) if amodal is not None else None
    if full_box is not None and (box is None or box[2] * box[3] < 0.4 * full_box[2] * full_box[3]):
        # Hidden too much: a detector would not see this person.  Drop the occluders and passers.
        others = [(f, r) for f, r in others if r == "bystander"]
        occ_kind = None
        edge["occluder"] = edge["passer"] = False
        frame, vis, amodal, other_boxes = draw(cam, bg, ground_row)
        box = _box_of(vis)
    if box is None:
        raise RuntimeError("seed %d: the person is outside the frame (distance %.1f m)" % (seed, d))
    missing = [e for e in opts.force_edge if not edge[e]]
    if missing:  # e.g. no room for a passer-by at 3 m, or it hid the person: the caller draws a new seed
        raise RuntimeError("seed %d: forced edge case %s could not be staged" % (seed, ", ".join(missing)))
    exposure = 1.0
    if style.auto_exposure:
        exposure = auto_exposure_gain(frame, np.random.default_rng([seed, 6]), edge["poor_light"])
        frame = exposed(frame, exposure)
        # Past 2x the exposure time is spent (AE_GAIN's note) and analog gain lifts the noise too.
        noise_gain = max(1.0, exposure / 2.0)
        params["shot"] *= noise_gain
        params["read"] *= noise_gain
        params["auto_exposure"] = exposure
    image = sensor.apply(frame, params)
    visible_hand = None if gesture_hand is None else hand_visibility(vis, amodal, gesture_hand)

    hr = None
    crop = crop_rect(box, WIDTH, HEIGHT)
    if opts.hr_size > 0:
        S = opts.hr_size
        hcam = cam.zoomed_to(crop[0], crop[1], crop[2], crop[3], S, S)
        if is_photo:
            hbg = backdrop.render(crop[0], crop[1], crop[2], crop[3], S, S)
            hbg = hbg * photo_dim
            hground = (ground_row - crop[1]) * S / crop[3]
        else:
            hbg = backdrop.render(hcam, light)
            hground = None
        hframe = draw(hcam, hbg, hground)[0]
        if exposure != 1.0:
            hframe = exposed(hframe, exposure)
        hr = sensor.apply(hframe, params, zoomed=True)

    label = {
        "gesture": gesture,
        "distance_m": round(d, 3),
        "person_box": box,
        "person_box_full": full_box,
        "hand_box": gesture_hand,
        # The figure's true joints in image pixels (COCO names, the figure's own sides; amodal: where
        # the joint is, seen or not), for measuring pose nets on the renders (synth/realism.py).
        "joints": {name: [round(float(u), 2), round(float(v), 2)]
                   for name, (u, v) in sorted((n, cam.project_world(p)[:2]) for n, p in target.joints.items())},
        # 0-1, how much of hand_box the camera sees (hand_visibility); None for NONE.
        "hand_visible": visible_hand,
        "arm": None if gesture == "none" else arm,
        "camera": cam.label(),
        "seed": int(seed),
        "background": backdrop.id,
        "background_licence": backdrop.licence,
        "background_kind": "photo" if is_photo else ("room" if backdrop.indoor else "outdoor"),
        # A procedural scene's clutter texture ({id, licence}; train split only), else None.
        "background_clutter": None if is_photo else backdrop.clutter_label,
        "background_mirrored": bool(is_photo and backdrop.flip),
        "split": split,
        "none_pose": none_pose,
        **({} if opts.figure == 1 else {"arm_placement": arm_placement}),
        "edge_cases": sorted(k for k, v in edge.items() if v),
        "occluder": occ_kind,
        "bystanders": sum(1 for _, r in others if r == "bystander"),
        "other_person_boxes": other_boxes,
        "person_height_m": round(body.H, 3),
        "hr_crop": [int(v) for v in crop],
        "hr_size": [opts.hr_size, opts.hr_size] if hr is not None else None,
        "sensor": {k: (round(v, 4) if isinstance(v, float) else v) for k, v in params.items() if k != "noise_seed"},
    }
    return {"image": image, "hr_image": hr, "label": label}
