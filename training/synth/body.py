"""A parametric human figure built from round cones, ellipsoids and boxes, posed per gesture.

Body frame: x = the person's right, y = the direction the person faces, z = up; origin on the ground
under the pelvis.  A right-hand pose is written once; the left-arm version mirrors x, and the hand
frame follows handedness so a mirrored right hand is a correct left hand.
"""
import math

import numpy as np

from training.urgr_train.gestures import GESTURES  # noqa: F401  (the class list: include/urgr/common/gestures.def)

# Part tags (used by shading and shadow culling).  Furniture (the chair of a sitting person) is split
# off into its own object by the scene so the person box does not include it.
# Torso ellipsoids are shaded with blended normals so their union reads as one smooth trunk.
PART_BODY, PART_HEAD, PART_HAIR, PART_HAND, PART_FINGER, PART_PROP, PART_FURNITURE, PART_TORSO = range(8)

NONE_POSES = ["relaxed", "pockets", "crossed", "phone_front", "phone_ear", "hips", "waving_other",
              "carry_box", "carry_bag", "chin", "both_up", "behind_back"]
NONE_POSE_WEIGHTS = np.array([0.20, 0.09, 0.09, 0.10, 0.06, 0.08, 0.10, 0.08, 0.06, 0.05, 0.05, 0.04])

SKIN_TONES = np.array([(0.96, 0.80, 0.69), (0.90, 0.70, 0.55), (0.80, 0.58, 0.43), (0.62, 0.43, 0.30),
                       (0.45, 0.30, 0.20), (0.30, 0.20, 0.14)])
HAIR_COLOURS = np.array([(0.05, 0.04, 0.035), (0.13, 0.08, 0.05), (0.28, 0.18, 0.10), (0.62, 0.50, 0.30),
                         (0.55, 0.55, 0.55), (0.45, 0.18, 0.07), (0.85, 0.85, 0.82)])
HAIR_WEIGHTS = np.array([0.32, 0.25, 0.16, 0.10, 0.08, 0.04, 0.05])


def _n(v):
    v = np.asarray(v, dtype=np.float64)
    return v / max(np.linalg.norm(v), 1e-12)


def _rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


class Prim:
    """One shape.  kind: 'cone' (a, b, ra, rb), 'ell' (c, R, r) or 'box' (c, R, e).  mat / mat2 / split:
    a cone uses mat2 beyond the fraction `split` of its length (sleeve ends, shorts, gloves)."""
    __slots__ = ("kind", "a", "b", "ra", "rb", "c", "R", "r", "mat", "mat2", "split", "part")

    def __init__(self, kind, mat, part=PART_BODY, mat2=None, split=2.0, **kw):
        self.kind, self.mat, self.part = kind, mat, part
        self.mat2 = mat if mat2 is None else mat2
        self.split = split
        self.a = self.b = self.c = self.R = self.r = None
        self.ra = self.rb = 0.0
        for k, v in kw.items():
            setattr(self, k, np.asarray(v, dtype=np.float64) if k in ("a", "b", "c", "R", "r") else v)

    def transformed(self, R, T):
        q = Prim(self.kind, self.mat, self.part, self.mat2, self.split)
        q.ra, q.rb = self.ra, self.rb
        if self.kind == "cone":
            q.a, q.b = R @ self.a + T, R @ self.b + T
        else:
            q.c, q.R, q.r = R @ self.c + T, R @ self.R, self.r
        return q

    def bound_sphere(self):
        if self.kind == "cone":
            c = 0.5 * (self.a + self.b)
            return c, 0.5 * np.linalg.norm(self.b - self.a) + max(self.ra, self.rb)
        return self.c, float(np.linalg.norm(self.r) if self.kind == "box" else np.max(self.r))

    def aabb(self):
        if self.kind == "cone":
            lo = np.minimum(self.a - self.ra, self.b - self.rb)
            hi = np.maximum(self.a + self.ra, self.b + self.rb)
            return lo, hi
        ext = np.abs(self.R) @ self.r  # tight for boxes, conservative for ellipsoids
        return self.c - ext, self.c + ext


def cone(a, b, ra, rb, mat, part=PART_BODY, mat2=None, split=2.0):
    return Prim("cone", mat, part, mat2, split, a=a, b=b, ra=ra, rb=rb)


def ell(c, R, r, mat, part=PART_BODY):
    return Prim("ell", mat, part, c=c, R=R, r=r)


def boxp(c, R, e, mat, part=PART_PROP):
    return Prim("box", mat, part, c=c, R=R, r=e)


def ik_two_bone(s, target, l1, l2, pole):
    """Elbow/knee and end positions reaching `target` from `s` with the joint bent toward `pole`."""
    d = target - s
    dist = np.linalg.norm(d)
    dist_c = min(max(dist, abs(l1 - l2) + 1e-3), (l1 + l2) * 0.999)
    axis = d / max(dist, 1e-9)
    cos_a = (l1 * l1 + dist_c * dist_c - l2 * l2) / (2 * l1 * dist_c)
    sin_a = math.sqrt(max(0.0, 1 - cos_a * cos_a))
    perp = pole - axis * (pole @ axis)
    if np.linalg.norm(perp) < 1e-6:
        perp = np.cross(axis, [1.0, 0.0, 0.0])
    perp = _n(perp)
    mid = s + l1 * (cos_a * axis + sin_a * perp)
    end = s + axis * dist_c
    return mid, end


def hand_frame(f, right, n=None, t=None):
    """Orthonormal (f, n, t): f = from wrist toward the knuckles, n = out of the palm, t = thumb side.
    Right hand: t = f x n.  Left hand: t = n x f.  Give either n or t."""
    f = _n(f)
    if n is not None:
        n = _n(n - f * (n @ f))
        t = np.cross(f, n) if right else np.cross(n, f)
    else:
        t = _n(t - f * (t @ f))
        n = np.cross(t, f) if right else np.cross(f, t)
    return f, n, t


class Body:
    """Random body shape and appearance."""

    def __init__(self, rng, gloves=False):
        self.H = float(np.clip(rng.normal(1.72, 0.09), 1.50, 1.98))
        self.s = self.H / 1.75
        self.girth = float(rng.uniform(0.85, 1.22))
        self.shoulder = float(rng.uniform(0.9, 1.12))
        self.hips = float(rng.uniform(0.9, 1.2))
        self.belly = float(rng.uniform(0.0, 1.0) ** 3)
        self.limb = float(rng.uniform(0.85, 1.2)) * (0.5 + 0.5 * self.girth)
        self.hand_scale = self.s * float(rng.uniform(0.92, 1.08))
        self.mats = []
        t = rng.uniform(0, len(SKIN_TONES) - 1)
        i = int(t)
        skin = SKIN_TONES[i] * (1 - (t - i)) + SKIN_TONES[min(i + 1, len(SKIN_TONES) - 1)] * (t - i)
        skin = np.clip(skin * rng.uniform(0.95, 1.05, 3), 0, 1)
        self.skin = self._mat(skin, "skin", rng, spec=0.12)
        hair = HAIR_COLOURS[rng.choice(len(HAIR_COLOURS), p=HAIR_WEIGHTS / HAIR_WEIGHTS.sum())]
        self.hair = self._mat(np.clip(hair * rng.uniform(0.85, 1.15, 3), 0, 1), "hair", rng, spec=0.15)
        self.hair_style = rng.choice(["short", "long", "bald", "cap", "bun"], p=[0.45, 0.25, 0.08, 0.14, 0.08])
        self.top = self._mat(_cloth_colour(rng), rng.choice(["solid", "solid", "stripes", "checks", "noise", "print"]), rng)
        pants_kind = rng.choice(["jeans", "dark", "khaki", "grey", "colour"], p=[0.4, 0.25, 0.15, 0.1, 0.1])
        pants_col = {"jeans": (0.16, 0.23, 0.40), "dark": (0.07, 0.07, 0.08), "khaki": (0.55, 0.49, 0.36),
                     "grey": (0.40, 0.40, 0.42)}.get(pants_kind)
        pants_col = _cloth_colour(rng) if pants_col is None else np.clip(np.array(pants_col) * rng.uniform(0.8, 1.2, 3), 0, 1)
        self.pants = self._mat(pants_col, "denim" if pants_kind == "jeans" else "noise", rng)
        shoe = rng.choice([(0.05, 0.05, 0.05), (0.85, 0.85, 0.85), (0.30, 0.18, 0.10), tuple(_cloth_colour(rng))])
        self.shoes = self._mat(np.array(shoe), "solid", rng, spec=0.1)
        self.sleeve = rng.choice([0.45, 1.0, 2.0], p=[0.35, 0.15, 0.5])  # fraction of forearm/upper covered
        self.shorts = rng.random() < 0.15
        self.skirt = (not self.shorts) and rng.random() < 0.1
        self.backpack = rng.random() < 0.12
        self.pack = self._mat(_cloth_colour(rng), "noise", rng)
        self.gloves = bool(gloves)
        self.glove = self._mat(np.array(rng.choice([(0.05, 0.05, 0.05), (0.9, 0.85, 0.2), (0.2, 0.3, 0.6),
                                                     (0.95, 0.95, 0.95), (0.5, 0.35, 0.2)])), "noise", rng)
        self.cap = self._mat(_cloth_colour(rng), "solid", rng)
        self.prop = self._mat(np.array(rng.choice([(0.55, 0.42, 0.28), (0.08, 0.08, 0.09), (0.7, 0.7, 0.72)])),
                              "noise", rng)
        # The face (eyes, brows, mouth) takes no random draw: each seed renders the same figure as it did
        # before the face was added, now with one.
        self.eye = self._plain_mat((0.05, 0.04, 0.035))
        self.eye_white = self._plain_mat((0.78, 0.74, 0.70))
        self.lips = self._plain_mat(np.clip(np.asarray(skin) * np.array([0.78, 0.55, 0.55]), 0, 1))

    def _plain_mat(self, albedo, spec=0.08):
        """A material without texture or random parameters."""
        albedo = np.asarray(albedo, dtype=np.float64)
        self.mats.append({"albedo": albedo, "pattern": "skin", "spec": spec, "albedo2": albedo, "scale": 10.0,
                          "phase": [0.0] * 8, "noise": 0.0})
        return len(self.mats) - 1

    def _mat(self, albedo, pattern, rng, spec=0.04):
        m = {"albedo": np.asarray(albedo, dtype=np.float64), "pattern": str(pattern), "spec": spec,
             "albedo2": _cloth_colour(rng) if rng.random() < 0.7 else np.asarray(albedo) * 0.55,
             "scale": float(rng.uniform(6, 22)), "phase": rng.uniform(0, 6.3, 8).tolist(),
             "noise": float(rng.uniform(0.04, 0.16))}
        self.mats.append(m)
        return len(self.mats) - 1


def _cloth_colour(rng):
    h = rng.random()
    s = rng.choice([rng.uniform(0, 0.15), rng.uniform(0.2, 0.85)])
    v = rng.uniform(0.12, 0.92)
    i = int(h * 6) % 6
    f = h * 6 - int(h * 6)
    p, q, t = v * (1 - s), v * (1 - s * f), v * (1 - s * (1 - f))
    return np.array([(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][i])


class ArmPose:
    """Upper-arm / forearm directions or a wrist target, and the hand's shape and orientation."""

    def __init__(self, u=None, v=None, target=None, pole=None, f=None, n=None, t=None,
                 curls=(0.35, 0.4, 0.45, 0.5), curls2=None, thumb="relaxed", hidden=False, prop=None):
        self.u, self.v, self.target, self.pole = u, v, target, pole
        self.f, self.n, self.t = f, n, t
        self.curls = curls
        self.curls2 = curls if curls2 is None else curls2
        self.thumb, self.hidden, self.prop = thumb, hidden, prop


def _U(rng, a, b):
    return float(rng.uniform(a, b))


# Sleeves and trouser legs stand off the limb they cover: their radius over the bare limb's (figure 2).
# Cloth-covered limbs as thin as bare ones made a stick figure of far users; at 1.25 the shipped detector
# found 86.7 % of 195 fully visible users at 8-20 m (84.1 % at 1.0, 86.2 % at 1.4) and the pose's wrist
# fell within a hand length for 73.8 % (72.1 / 74.8 %).
CLOTH_LOOSENESS = 1.25
# Figure 3's girth over the earlier figures': their mean breadths at 1.75 m, hips 33.7 cm and chest
# 31.8 cm, are a bare adult's (standing hip breadth about 34.5-36.5 cm, chest breadth 28-33 cm), with
# nothing for clothes on the torso; 1.15 gives 38.7 and 36.5 cm, a clothed adult's. The shipped
# detector on the full frame finds more of the fully visible val users at 2-20 m with it (363 renders:
# 72.5 -> 78.0 %, mean score 0.492 -> 0.534; 1.3 would give 80.7 %, past a clothed adult's breadth);
# the pose's wrists stay level. On the test split's renders broader legs alone gave a third of the
# girth's gain, a torso without the waist's narrowing nothing.
BULK = 1.15
# Hip-joint height as a fraction of stature for straight legs (ankle 0.045 H + legs 0.495 H).
HIP_FRAC = 0.045 + 0.495 * 0.995

FIST = (1.55, 1.6, 1.6, 1.6)
FIST2 = (1.75, 1.8, 1.8, 1.8)


def gesture_arm(gesture, rng):
    """Right-arm pose for a gesture (body frame)."""
    if gesture == "pointing":
        u = _n([1, _U(rng, -0.1, 0.5), _U(rng, -0.15, 0.3)])
        v = _n(u + rng.normal(0, 0.06, 3))
        return ArmPose(u=u, v=v, f=v, n=_n([0, _U(rng, -0.2, 0.6), -1]),
                       curls=(_U(rng, 0, 0.15), 1.5, 1.55, 1.6), curls2=(_U(rng, 0, 0.15), 1.7, 1.75, 1.8),
                       thumb="tucked")
    if gesture in ("thumbs_up", "thumbs_down"):
        up = gesture == "thumbs_up"
        if rng.random() < 0.6:  # elbow bent, fist in front of the chest
            u = _n([_U(rng, 0.15, 0.6), _U(rng, 0.1, 0.6), -1])
            v = _n([_U(rng, 0.15, 0.9), 1, _U(rng, -0.1, 0.5) if up else _U(rng, -0.3, 0.3)])
        else:  # arm reaching forward / forward-out
            u = _n([_U(rng, 0.2, 0.8), 1, _U(rng, -0.7, 0.0)])
            v = _n(u + np.array([0, 0, _U(rng, 0.0, 0.4)]) + rng.normal(0, 0.08, 3))
        f = _n(v + rng.normal(0, 0.1, 3))
        return ArmPose(u=u, v=v, f=f, t=np.array([0, _U(rng, -0.2, 0.2), 1.0 if up else -1.0]),
                       curls=FIST, curls2=FIST2, thumb="up")
    if gesture == "stop":
        if rng.random() < 0.8:
            u = _n([_U(rng, 0.0, 0.4), 1, _U(rng, -0.3, 0.3)])
            v = _n(u + rng.normal(0, 0.05, 3))
        else:
            u = _n([_U(rng, 0.1, 0.45), 1, _U(rng, -0.8, -0.2)])
            v = _n([_U(rng, -0.1, 0.2), _U(rng, 0.2, 0.8), 1])
        spread = _U(rng, 0.0, 0.12)
        return ArmPose(u=u, v=v, f=_n([_U(rng, -0.15, 0.15), _U(rng, -0.35, 0.05), 1]), n=np.array([0, 1.0, 0]),
                       curls=tuple(_U(rng, -0.05, 0.15) for _ in range(4)), curls2=(0.05, 0.05, 0.05, 0.08),
                       thumb="out", prop=("spread", spread))
    if gesture == "beckoning":
        u = _n([_U(rng, 0.05, 0.45), 1, _U(rng, -0.7, -0.1)])
        v = _n([_U(rng, -0.15, 0.3), 1, _U(rng, -0.1, 0.4)])
        c1 = _U(rng, 0.4, 1.4)
        return ArmPose(u=u, v=v, f=_n(v * np.array([1, 1, 0.3])), n=np.array([0, _U(rng, -0.3, 0.1), 1.0]),
                       curls=tuple(c1 + _U(rng, -0.15, 0.15) for _ in range(4)),
                       curls2=tuple(_U(rng, 0.5, 1.5) for _ in range(4)), thumb="relaxed")
    raise ValueError("gesture_arm: unknown gesture %r" % gesture)


# Figure 2 performs a share of the gestures in another arm placement than gesture_arm's (height, reach,
# elbow bend, out to the side), keeping each class's hand shape and, for pointing, the arm's side (the
# behaviour layer steps toward it). A placement is drawn from its own random stream, so the scene's
# other draws stay those of figure 1.
ARM_VARIETY = 0.35
ARM_PLACEMENTS = {
    "pointing": ("forward_out", "raised", "elbow_bent"),
    "thumbs_up": ("low_out", "high"),
    "thumbs_down": ("low_out", "out_to_side"),
    "stop": ("out_to_side", "high"),
    "beckoning": ("raised_palm_in", "low_out"),
}


def placed_arm(gesture, placement, rng):
    """gesture_arm's right-arm pose for `gesture` moved to another placement (ARM_PLACEMENTS): the same
    hand shape, another upper arm (u) and forearm (v) direction and the hand turned with them."""
    base = gesture_arm(gesture, rng)
    if placement not in ARM_PLACEMENTS.get(gesture, ()):
        raise ValueError("placed_arm: %r is not a placement of %r" % (placement, gesture))
    if gesture == "pointing":
        if placement == "forward_out":  # ahead and out to the arm's side
            u = _n([_U(rng, 0.5, 1.0), 1, _U(rng, -0.15, 0.25)])
            v = _n(u + rng.normal(0, 0.06, 3))
        elif placement == "raised":  # up and out, as at something high
            u = _n([1, _U(rng, -0.1, 0.4), _U(rng, 0.35, 0.8)])
            v = _n(u + rng.normal(0, 0.06, 3))
        else:  # the elbow low and bent, the forearm out to the side
            u = _n([_U(rng, 0.4, 0.8), _U(rng, 0.0, 0.4), -1])
            v = _n([1, _U(rng, 0.0, 0.5), _U(rng, -0.1, 0.3)])
        base.u, base.v, base.f = u, v, v
        return base
    if gesture in ("thumbs_up", "thumbs_down"):
        if placement == "low_out":  # the fist out at the hip, forearm forward-out
            u = _n([_U(rng, 0.3, 0.7), _U(rng, 0.0, 0.4), -1])
            v = _n([_U(rng, 0.4, 0.9), _U(rng, 0.4, 1.0), _U(rng, -0.3, 0.3)])
        elif placement == "high":  # the fist raised at head height
            u = _n([_U(rng, 0.6, 1.0), _U(rng, 0.2, 0.6), _U(rng, -0.1, 0.3)])
            v = _n([_U(rng, -0.1, 0.3), _U(rng, 0.1, 0.5), 1])
        else:  # the whole arm out to the side
            u = _n([1, _U(rng, 0.0, 0.4), _U(rng, -0.6, -0.1)])
            v = _n(u + rng.normal(0, 0.08, 3))
        base.u, base.v, base.f = u, v, _n(v + rng.normal(0, 0.1, 3))
        return base
    if gesture == "stop":
        if placement == "out_to_side":  # upper arm out to the side, forearm up, palm to the camera
            base.u = _n([1, _U(rng, 0.1, 0.5), _U(rng, -0.3, 0.1)])
            base.v = _n([_U(rng, -0.1, 0.2), _U(rng, 0.0, 0.3), 1])
        else:  # the arm forward and raised above the shoulder
            base.u = _n([_U(rng, 0.0, 0.4), 1, _U(rng, 0.25, 0.7)])
            base.v = _n(base.u + rng.normal(0, 0.05, 3))
        return base
    # beckoning
    if placement == "raised_palm_in":  # forearm up in front of the shoulder, palm toward the body
        base.u = _n([_U(rng, 0.3, 0.7), _U(rng, 0.3, 0.8), _U(rng, -0.7, -0.2)])
        base.v = _n([_U(rng, -0.2, 0.2), _U(rng, 0.2, 0.6), 1])
        base.f = _n(base.v + np.array([0, 0.2, 0]))
        base.n = _n([0, -1.0, _U(rng, -0.2, 0.3)])
    else:  # the hand low and out to the side, palm up
        base.u = _n([_U(rng, 0.3, 0.7), _U(rng, 0.0, 0.4), -1])
        base.v = _n([_U(rng, 0.4, 0.9), _U(rng, 0.5, 1.0), _U(rng, -0.2, 0.2)])
        base.f = _n(base.v * np.array([1, 1, 0.3]))
    return base


def relaxed_arm(rng):
    u = _n([_U(rng, 0.05, 0.25), _U(rng, -0.15, 0.15), -1])
    v = _n([_U(rng, -0.05, 0.15), _U(rng, 0.0, 0.45), -1])
    return ArmPose(u=u, v=v, f=v, n=np.array([-1.0, _U(rng, -0.5, 0.5), 0]),
                   curls=tuple(_U(rng, 0.15, 0.6) for _ in range(4)), thumb="relaxed")


def raised_arm(rng):
    u = _n([_U(rng, 0.4, 1.0), _U(rng, -0.2, 0.4), _U(rng, 0.3, 1.0)])
    v = _n([_U(rng, -0.3, 0.3), _U(rng, -0.2, 0.3), 1])
    return ArmPose(u=u, v=v, f=v, n=_n([_U(rng, -0.5, 0.5), 1, 0]),
                   curls=tuple(_U(rng, 0.0, 0.4) for _ in range(4)), thumb="out")


class Pose:
    """Everything that places the figure's joints."""

    def __init__(self, right, left, stance="stand", head_yaw=0.0, head_pitch=0.0, lean=0.0, twist=0.0,
                 side_lean=0.0, body_prop=None):
        self.right, self.left, self.stance = right, left, stance
        self.head_yaw, self.head_pitch = head_yaw, head_pitch
        self.lean, self.twist, self.side_lean, self.body_prop = lean, twist, side_lean, body_prop


def sample_pose(rng, gesture, arm, both_arms_up=False, sitting=False, walking=False, placement_rng=None,
                arm_variety=0.0):
    """Pose for `gesture` done with `arm` ('left'/'right'; ignored for none).  Returns (pose, extra)
    where extra names the everyday pose for none, or for a gesture the arm's placement ('default' or one
    of ARM_PLACEMENTS, drawn from placement_rng with probability arm_variety; None without placement_rng)."""
    lean = _U(rng, -0.05, 0.08)
    twist = _U(rng, -0.2, 0.2)
    head_yaw, head_pitch = _U(rng, -0.35, 0.35), _U(rng, -0.15, 0.15)
    stance = "sit" if sitting else ("walk" if walking else rng.choice(["stand", "stand", "shift"]))
    extra = None
    body_prop = None
    if gesture == "none":
        extra = str(rng.choice(NONE_POSES, p=NONE_POSE_WEIGHTS / NONE_POSE_WEIGHTS.sum()))
        if both_arms_up:
            extra = "both_up"
        side = rng.random() < 0.5
        if extra == "relaxed":
            a, b = relaxed_arm(rng), relaxed_arm(rng)
        elif extra == "pockets":
            a = ArmPose(target=np.array([0.17, 0.06, 0.50]), pole=np.array([1.0, -0.4, 0]), hidden=True)
            b = ArmPose(target=np.array([0.17, 0.06, 0.50]), pole=np.array([1.0, -0.4, 0]), hidden=True) \
                if rng.random() < 0.7 else relaxed_arm(rng)
        elif extra == "crossed":
            a = ArmPose(target=np.array([-0.12, 0.16, 0.70]), pole=np.array([0.6, 0.0, -1.0]), hidden=True)
            b = ArmPose(target=np.array([-0.13, 0.12, 0.68]), pole=np.array([0.6, 0.0, -1.0]), hidden=True)
        elif extra == "phone_front":
            a = ArmPose(target=np.array([_U(rng, -0.06, 0.06), _U(rng, 0.25, 0.35), _U(rng, 0.72, 0.82)]),
                        pole=np.array([0.6, 0, -1.0]), f=np.array([-0.3, 0.3, 1.0]), n=np.array([0, -1.0, 0.5]),
                        curls=(0.9, 1.0, 1.1, 1.2), thumb="relaxed", prop="phone")
            b = relaxed_arm(rng)
            head_pitch = _U(rng, 0.25, 0.5)
        elif extra == "phone_ear":
            a = ArmPose(target=np.array([0.07, 0.0, 0.90]), pole=np.array([0.8, 0.2, -1.0]),
                        f=np.array([0, 0.2, 1.0]), n=np.array([-1.0, 0, 0]), curls=(0.9, 1.0, 1.1, 1.2), prop="phone")
            b = relaxed_arm(rng)
        elif extra == "hips":
            a = ArmPose(target=np.array([0.16, -0.02, 0.58]), pole=np.array([1.0, -0.6, 0]),
                        f=np.array([-0.3, 0, -1.0]), n=np.array([-1.0, 0, 0]), curls=(0.3, 0.3, 0.3, 0.3))
            b = ArmPose(target=np.array([0.16, -0.02, 0.58]), pole=np.array([1.0, -0.6, 0]),
                        f=np.array([-0.3, 0, -1.0]), n=np.array([-1.0, 0, 0]), curls=(0.3, 0.3, 0.3, 0.3)) \
                if rng.random() < 0.7 else relaxed_arm(rng)
        elif extra == "waving_other":
            a = raised_arm(rng)
            a.curls = tuple(_U(rng, 0.0, 0.25) for _ in range(4))
            a.n = _n([1.0, _U(rng, -0.5, 0.5), 0])  # palm toward someone at the side
            b = relaxed_arm(rng)
            head_yaw = _U(rng, 0.5, 1.0) * (1 if side else -1)
            twist = _U(rng, 0.2, 0.5) * (1 if side else -1)
        elif extra == "carry_box":
            w = _U(rng, 0.13, 0.22)
            z = _U(rng, 0.52, 0.66)
            body_prop = ("box", np.array([0, _U(rng, 0.2, 0.3), z]), np.array([w + 0.02, _U(rng, 0.1, 0.18),
                                                                                 _U(rng, 0.1, 0.2)]))
            a = ArmPose(target=np.array([w, 0.22, z]), pole=np.array([0.7, -0.3, -1.0]),
                        f=np.array([-0.2, 1.0, 0]), n=np.array([-1.0, 0, 0]), curls=(0.5, 0.5, 0.5, 0.5))
            b = ArmPose(target=np.array([w, 0.22, z]), pole=np.array([0.7, -0.3, -1.0]),
                        f=np.array([-0.2, 1.0, 0]), n=np.array([-1.0, 0, 0]), curls=(0.5, 0.5, 0.5, 0.5))
        elif extra == "carry_bag":
            a = relaxed_arm(rng)
            a.u, a.v = _n([0.12, 0, -1]), _n([0.05, 0.05, -1])
            a.curls, a.prop = (1.4, 1.5, 1.5, 1.5), "bag"
            b = relaxed_arm(rng)
        elif extra == "chin":
            a = ArmPose(target=np.array([0.0, 0.14, 0.86]), pole=np.array([0.5, 0.2, -1.0]),
                        f=np.array([0, 0.3, 1.0]), n=np.array([0, -1.0, 0]), curls=(1.2, 1.3, 1.4, 1.4))
            b = relaxed_arm(rng) if rng.random() < 0.5 else \
                ArmPose(target=np.array([-0.1, 0.15, 0.70]), pole=np.array([0.6, 0.0, -1.0]), hidden=True)
        elif extra == "both_up":
            a, b = raised_arm(rng), raised_arm(rng)
        else:  # behind_back
            a = ArmPose(target=np.array([0.06, -0.16, 0.52]), pole=np.array([1.0, -0.2, 0]), hidden=True)
            b = ArmPose(target=np.array([0.06, -0.16, 0.52]), pole=np.array([1.0, -0.2, 0]), hidden=True)
        right, left = (a, b) if side else (b, a)
    else:
        g = gesture_arm(gesture, rng)
        if placement_rng is not None:
            extra = "default"
            if placement_rng.random() < arm_variety:
                extra = str(placement_rng.choice(ARM_PLACEMENTS[gesture]))
                g = placed_arm(gesture, extra, placement_rng)
        o = raised_arm(rng) if both_arms_up else (
            relaxed_arm(rng) if rng.random() < 0.7 else
            ArmPose(target=np.array([0.17, 0.06, 0.50]), pole=np.array([1.0, -0.4, 0]), hidden=True)
            if rng.random() < 0.5 else
            ArmPose(target=np.array([0.16, -0.02, 0.58]), pole=np.array([1.0, -0.6, 0]),
                    f=np.array([-0.3, 0, -1.0]), n=np.array([-1.0, 0, 0]), curls=(0.3, 0.3, 0.3, 0.3)))
        right, left = (g, o) if arm == "right" else (o, g)
    pose = Pose(right, left, stance, head_yaw, head_pitch, lean, twist, _U(rng, -0.04, 0.04), body_prop)
    return pose, extra


def _mirror(v):
    return None if v is None else np.array([-v[0], v[1], v[2]])


def build_figure(body, pose, rng, joints=None, cloth_looseness=CLOTH_LOOSENESS, bulk=1.0):
    """Primitives of the posed figure in the body frame (feet on z = 0). `joints`, when a dict, receives
    the skeleton's joints in the same frame under COCO's keypoint names (the figure's own left and
    right): nose, shoulders, elbows, wrists, hips, knees, ankles. Recording them draws nothing from rng.
    bulk scales the body's girth (torso, hips and legs; BULK)."""
    joints = {} if joints is None else joints
    side_name = {1: "right", -1: "left"}
    H, s, g = body.H, body.s, body.girth * bulk
    prims = []
    ankle_h = 0.045 * H
    l_thigh, l_shin = 0.245 * H, 0.25 * H
    hip_z = ankle_h + (l_thigh + l_shin) * 0.995
    hip_w = 0.052 * H * (0.7 + 0.3 * body.hips)
    top, pants, skin = body.top, body.pants, body.skin
    leg_r = 0.085 * s * g
    # Legs (two-bone IK toward ankle targets; the pelvis drops so both feet reach the ground).
    if pose.stance == "sit":
        seat_h = _U(rng, 0.42, 0.5)
        hip_z = seat_h + leg_r * 0.9
        ank = [np.array([sx * _U(rng, 0.1, 0.18), _U(rng, 0.35, 0.5), ankle_h]) for sx in (1, -1)]
        poles = [np.array([0, 1.0, 1.0])] * 2
        prims += [boxp([0, 0.05, seat_h - 0.025], np.eye(3), [0.23, 0.22, 0.025], body.prop, PART_FURNITURE),
                  boxp([0, -0.19, seat_h + 0.24], np.eye(3), [0.22, 0.02, 0.2], body.prop, PART_FURNITURE)]
        for lx in (-0.2, 0.2):
            for ly in (-0.17, 0.24):
                prims.append(boxp([lx, ly, (seat_h - 0.05) / 2], np.eye(3), [0.018, 0.018, (seat_h - 0.05) / 2],
                                  body.prop, PART_FURNITURE))
    elif pose.stance == "walk":
        step = _U(rng, 0.18, 0.34)
        ank = [np.array([0.1, step, ankle_h + 0.01]), np.array([-0.1, -step, ankle_h + 0.05])]
        if rng.random() < 0.5:
            ank = [np.array([0.1, -step, ankle_h + 0.05]), np.array([-0.1, step, ankle_h + 0.01])]
        poles = [np.array([0, 1.0, 0])] * 2
    else:
        wide = _U(rng, 0.07, 0.17)
        shift = _U(rng, -0.05, 0.05) if pose.stance == "shift" else 0.0
        ank = [np.array([wide + shift, _U(rng, -0.06, 0.06), ankle_h]),
               np.array([-wide + shift, _U(rng, -0.06, 0.06), ankle_h])]
        poles = [np.array([0.1, 1.0, 0])] * 2
    if pose.stance != "sit":
        for side, a in zip((1, -1), ank):
            dh = math.hypot(a[0] - side * hip_w, a[1])
            reach = math.sqrt(max(((l_thigh + l_shin) * 0.99) ** 2 - dh * dh, 0.01))
            hip_z = min(hip_z, a[2] + reach)
    thigh_mat2 = skin if body.shorts else pants
    for side, a, pole in zip((1, -1), ank, poles):
        hip = np.array([side * hip_w, 0.0, hip_z])
        knee, ankle = ik_two_bone(hip, a, l_thigh, l_shin, pole)
        joints[side_name[side] + "_hip"], joints[side_name[side] + "_knee"] = hip.copy(), np.asarray(knee).copy()
        joints[side_name[side] + "_ankle"] = np.asarray(ankle).copy()
        cloth = 1.0 if body.shorts else cloth_looseness
        prims.append(cone(hip, knee, leg_r, 0.052 * s * g * cloth, pants, mat2=thigh_mat2, split=0.55))
        calf = knee + 0.35 * (ankle - knee)
        shin_mat = skin if body.shorts else pants
        prims.append(cone(knee, calf, 0.05 * s * g * cloth, 0.055 * s * g * cloth, shin_mat))
        prims.append(cone(calf, ankle, 0.055 * s * g * cloth, 0.033 * s * body.limb * cloth, shin_mat))
        yaw = side * _U(rng, 0.0, 0.25)
        fd = np.array([math.sin(yaw), math.cos(yaw), 0.0])
        heel = np.array([ankle[0], ankle[1], 0.042 * s]) - 0.035 * s * fd
        toe = np.array([ankle[0], ankle[1], 0.032 * s]) + 0.16 * s * fd
        if pose.stance == "walk" and a[2] > ankle_h + 0.02:
            heel[2] += 0.04
        prims.append(cone(heel, toe, 0.045 * s, 0.034 * s, body.shoes))
    # Torso: the upper body leans/twists about the waist.
    waist = np.array([0.0, 0.0, hip_z + 0.09 * H])
    Rt = _rot_z(pose.twist) @ _rot_x(pose.lean) @ _rot_y(pose.side_lean)

    def up(p):
        return Rt @ (np.asarray(p, dtype=np.float64) - waist) + waist

    def z_of(frac):
        """Height of a landmark given as a fraction of stature for a standing figure; everything above
        the hips moves with them (walking lowers them, sitting puts them on the seat)."""
        return hip_z + (frac - HIP_FRAC) * H

    pelvis_mat = pants
    prims.append(ell([0, -0.005 * s, hip_z + 0.04 * s], np.eye(3),
                     [0.155 * s * g * body.hips, 0.1 * s * g, 0.12 * s], pelvis_mat, PART_TORSO))
    if body.skirt:
        knee_z = hip_z - l_thigh * 0.95
        top_r = 0.14 * s * g * body.hips
        prims.append(cone([0, 0, hip_z + 0.02], [0, 0.02, max(knee_z + 0.08, 0.2)], top_r, top_r * 1.22, pants))
    prims.append(ell(up([0, 0.005 * s + body.belly * 0.025, z_of(0.615)]), Rt,
                     [0.135 * s * g, (0.092 + body.belly * 0.04) * s * g, 0.12 * s], top, PART_TORSO))
    # Widest at the armpits, narrowing to the waist.
    chest_c = up([0, 0.0, z_of(0.728)])
    prims.append(ell(chest_c, Rt, [0.152 * s * g * body.shoulder, 0.1 * s * g, 0.19 * s], top, PART_TORSO))
    sh_z = z_of(0.815)
    sh_w = 0.1 * H * body.shoulder * (0.85 + 0.15 * g)
    shoulders = {1: up([sh_w, -0.005, sh_z]), -1: up([-sh_w, -0.005, sh_z])}
    prims.append(cone(shoulders[1], shoulders[-1], 0.058 * s * g, 0.058 * s * g, top))
    neck_a, neck_b = up([0, 0.0, z_of(0.8)]), up([0, 0.012 * s, z_of(0.875)])
    prims.append(cone(neck_a, neck_b, 0.052 * s * (0.8 + 0.2 * g), 0.046 * s, skin))
    if body.backpack:
        prims.append(boxp(up([0, -0.17 * s * g, z_of(0.7)]), Rt, [0.15 * s, 0.07 * s, 0.2 * s], body.pack))
    # Head.
    Rh = Rt @ _rot_z(pose.head_yaw) @ _rot_x(-pose.head_pitch)
    head_c = up([0, 0.012 * s, z_of(0.935)])
    hr = np.array([0.078, 0.098, 0.118]) * s
    prims.append(ell(head_c, Rh, hr, skin, PART_HEAD))
    nose = head_c + Rh @ np.array([0, hr[1] * 0.95, -0.012 * s])
    prims.append(ell(nose, Rh, np.array([0.011, 0.018, 0.026]) * s, skin, PART_HEAD))
    joints["nose"] = np.asarray(nose).copy()
    # Eyes, brows and mouth, each just proud of the head's surface: nets trained on real people read
    # a faceless head as one seen from behind and swap the figure's left and right.
    for ex in (-0.032, 0.032):
        prims.append(ell(head_c + Rh @ (np.array([ex, 0.085, 0.012]) * s), Rh, np.array([0.015, 0.006, 0.007]) * s,
                         body.eye_white, PART_HEAD))
        prims.append(ell(head_c + Rh @ (np.array([ex, 0.088, 0.012]) * s), Rh, np.array([0.007, 0.005, 0.007]) * s,
                         body.eye, PART_HEAD))
        # An ear at each side of the head, skin, level with the eyes.
        prims.append(ell(head_c + Rh @ (np.array([1.02 * hr[0] / s * np.sign(ex), -0.005, 0.0]) * s), Rh,
                         np.array([0.012, 0.022, 0.03]) * s, skin, PART_HEAD))
        prims.append(ell(head_c + Rh @ (np.array([ex, 0.083, 0.034]) * s), Rh, np.array([0.018, 0.005, 0.004]) * s,
                         body.hair if body.hair_style != "bald" else body.eye, PART_HEAD))
    prims.append(ell(head_c + Rh @ (np.array([0, 0.088, -0.045]) * s), Rh, np.array([0.02, 0.005, 0.006]) * s,
                     body.lips, PART_HEAD))
    if body.hair_style != "bald":
        prims.append(ell(head_c + Rh @ (np.array([0, -0.018, 0.02]) * s), Rh, hr * np.array([1.06, 1.02, 0.99]),
                         body.hair, PART_HAIR))
        if body.hair_style == "long":
            prims.append(ell(head_c + Rh @ (np.array([0, -0.045, -0.09]) * s), Rh,
                             np.array([0.085, 0.06, 0.14]) * s, body.hair, PART_HAIR))
        elif body.hair_style == "bun":
            prims.append(ell(head_c + Rh @ (np.array([0, -0.09, 0.06]) * s), Rh, np.array([0.04, 0.04, 0.04]) * s,
                             body.hair, PART_HAIR))
        elif body.hair_style == "cap":
            prims.append(ell(head_c + Rh @ (np.array([0, -0.005, 0.035]) * s), Rh,
                             hr * np.array([1.1, 1.06, 0.92]), body.cap, PART_HAIR))
            prims.append(boxp(head_c + Rh @ (np.array([0, 0.11, 0.04]) * s), Rh, np.array([0.07, 0.05, 0.006]) * s,
                              body.cap, PART_HAIR))
    # Arms.
    l_up, l_fore = 0.172 * H, 0.152 * H
    for side, ap in ((1, pose.right), (-1, pose.left)):
        right = side == 1
        mir = (lambda v: v) if right else _mirror
        S = shoulders[side]
        if ap.target is not None:
            T = up(mir(np.array([ap.target[0] * s * g, ap.target[1] * s, z_of(ap.target[2])])))
            E, W = ik_two_bone(S, T, l_up, l_fore, Rt @ mir(ap.pole))
        else:
            E = S + l_up * (Rt @ mir(ap.u))
            W = E + l_fore * (Rt @ mir(ap.v))
        for joint, point in (("shoulder", S), ("elbow", E), ("wrist", W)):
            joints[side_name[side] + "_" + joint] = np.asarray(point, dtype=np.float64).copy()
        fore_mat2 = skin if body.sleeve < 1.5 else top
        upper_split = body.sleeve if body.sleeve < 0.9 else 2.0
        upper_cloth = cloth_looseness if body.sleeve >= 0.9 else 1.0  # a sleeve down to the elbow or past it
        fore_cloth = cloth_looseness if body.sleeve > 1.5 else 1.0  # a long sleeve
        prims.append(cone(S, E, 0.05 * s * body.limb * upper_cloth, 0.04 * s * body.limb * upper_cloth, top,
                          mat2=skin, split=upper_split))
        fore_split = 0.0 if body.sleeve < 0.9 else (0.92 if body.sleeve > 1.5 else 0.0)
        prims.append(cone(E, W, 0.038 * s * body.limb * fore_cloth, 0.027 * s * body.limb * fore_cloth,
                          top if fore_split > 0 else skin, mat2=fore_mat2 if fore_split > 0 else skin,
                          split=fore_split if fore_split > 0 else 2.0))
        if ap.hidden:
            continue
        f = Rt @ mir(ap.f) if ap.f is not None else (W - E)
        n = None if ap.n is None else Rt @ mir(ap.n)
        t = None if ap.t is None else Rt @ mir(ap.t)
        if n is None and t is None:
            n = Rt @ mir(np.array([-1.0, 0, 0]))
        prims += hand_prims(W, hand_frame(f, right, n=n, t=t), ap, body)
        if ap.prop == "phone":
            fr, nr, tr = hand_frame(f, right, n=n, t=t)
            prims.append(boxp(W + fr * 0.09 * s + nr * 0.02 * s, np.stack([tr, fr, nr], 1),
                              np.array([0.036, 0.075, 0.005]) * s, body.prop))
        elif ap.prop == "bag":
            prims.append(boxp(W + np.array([0, 0, -0.2]) * s, Rt, np.array([0.04, 0.17, 0.15]) * s, body.pack))
    if pose.body_prop is not None:
        _, c, e = pose.body_prop
        prims.append(boxp(up([c[0], c[1] * s, z_of(c[2])]), Rt, e * s, body.prop))
    return prims


def hand_prims(W, frame, ap, body):
    f, n, t = frame
    hs = body.hand_scale
    mat = body.glove if body.gloves else body.skin
    out = [ell(W + f * 0.048 * hs + n * 0.002 * hs, np.stack([t, f, n], 1), np.array([0.043, 0.054, 0.018]) * hs,
               mat, PART_HAND)]
    spread = ap.prop[1] if isinstance(ap.prop, tuple) and ap.prop[0] == "spread" else 0.03
    offs = (0.028, 0.009, -0.01, -0.027)
    l1s = (0.046, 0.051, 0.048, 0.038)
    l2s = (0.042, 0.047, 0.044, 0.034)
    for i in range(4):
        k = W + f * 0.096 * hs + t * offs[i] * hs
        fi = _n(f + t * (1.5 - i) * spread)
        c1, c2 = ap.curls[i], ap.curls[i] + ap.curls2[i]
        d1 = math.cos(c1) * fi + math.sin(c1) * n
        d2 = math.cos(c2) * fi + math.sin(c2) * n
        j1 = k + d1 * l1s[i] * hs
        j2 = j1 + d2 * l2s[i] * hs
        r0 = 0.0095 * hs
        out.append(cone(k, j1, r0, r0 * 0.9, mat, PART_FINGER))
        out.append(cone(j1, j2, r0 * 0.9, r0 * 0.75, mat, PART_FINGER))
    base = W + f * 0.025 * hs + t * 0.03 * hs + n * 0.004 * hs
    if ap.thumb == "up":
        d1, d2 = _n(0.45 * f + t + 0.15 * n), _n(0.1 * f + t)
    elif ap.thumb == "out":
        d1, d2 = _n(0.6 * f + 0.8 * t + 0.2 * n), _n(0.8 * f + 0.6 * t)
    elif ap.thumb == "tucked":
        d1, d2 = _n(0.75 * f + 0.35 * t + 0.55 * n), _n(0.5 * f - 0.5 * t + 0.7 * n)
    else:
        d1, d2 = _n(0.7 * f + 0.55 * t + 0.4 * n), _n(0.9 * f + 0.3 * t + 0.3 * n)
    j1 = base + d1 * 0.045 * hs
    j2 = j1 + d2 * 0.036 * hs
    out.append(cone(base, j1, 0.013 * hs, 0.0105 * hs, mat, PART_FINGER))
    out.append(cone(j1, j2, 0.0105 * hs, 0.0085 * hs, mat, PART_FINGER))
    return out
