"""Vectorised ray casting of primitive lists, shading and ground shadows.

Each primitive is intersected only with the rays inside its own projected bounding box, which keeps a
figure of ~45 primitives at a few tens of milliseconds whatever its distance.
"""
import math

import numpy as np

from . import primitives as P
from .body import PART_FINGER, PART_FURNITURE, PART_HEAD, PART_TORSO


class Light:
    """Sun (or lamp) direction toward the light in world coordinates, colours in linear RGB."""

    def __init__(self, direction, sun, sky, ground):
        self.direction = np.asarray(direction, dtype=np.float64) / np.linalg.norm(direction)
        self.sun, self.sky, self.ground = (np.asarray(c, dtype=np.float32) for c in (sun, sky, ground))


class Figure:
    """Primitives in world coordinates plus the body->world transform (for stable cloth texture)."""

    def __init__(self, prims_body, mats, R, T):
        self.R, self.T = np.asarray(R, dtype=np.float64), np.asarray(T, dtype=np.float64)
        self.prims = [p.transformed(self.R, self.T) for p in prims_body]
        self.mats = mats

    def distance_from(self, cam):
        return float(np.linalg.norm(cam.world_to_cam(self.T + np.array([0, 0, 0.9]))))


def _cam_prim(p, cam):
    """Primitive parameters in camera coordinates."""
    if p.kind == "cone":
        return cam.world_to_cam(p.a), cam.world_to_cam(p.b)
    return cam.world_to_cam(p.c), cam.R @ p.R


def _screen_rect(lo, hi, cam):
    """Pixel rectangle covering a world AABB, or None if it is behind the camera."""
    xs = np.array([[lo[0], lo[1], lo[2]], [hi[0], lo[1], lo[2]], [lo[0], hi[1], lo[2]], [hi[0], hi[1], lo[2]],
                   [lo[0], lo[1], hi[2]], [hi[0], lo[1], hi[2]], [lo[0], hi[1], hi[2]], [hi[0], hi[1], hi[2]]])
    pc = cam.world_to_cam(xs)
    if np.any(pc[:, 2] < 0.05):
        return None
    uv = cam.project_cam(pc)
    return uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max()


def prim_rects(fig, cam):
    """Projected rectangle of every primitive (None where behind the camera)."""
    return [_screen_rect(*p.aabb(), cam) for p in fig.prims]


def figure_rect(fig, cam, rects=None):
    """Integer pixel rectangle (x0, y0, x1, y1) of the figure clamped to the image, or None."""
    rects = [r for r in (prim_rects(fig, cam) if rects is None else rects) if r is not None]
    if not rects:
        return None
    r = np.array(rects)
    x0, y0 = max(0, int(math.floor(r[:, 0].min()))), max(0, int(math.floor(r[:, 1].min())))
    x1, y1 = min(cam.width, int(math.ceil(r[:, 2].max()))), min(cam.height, int(math.ceil(r[:, 3].max())))
    if x1 <= x0 or y1 <= y0:
        return None
    return x0, y0, x1, y1


def _intersect(p, pc, o, d, want_normal=True):
    if p.kind == "cone":
        return P.round_cone(o[0], o[1], o[2], d[0], d[1], d[2], pc[0], pc[1], p.ra, p.rb, want_normal)
    fn = P.ellipsoid if p.kind == "ell" else P.box
    return fn(o[0], o[1], o[2], d[0], d[1], d[2], pc[0], pc[1], p.r, want_normal)


def cast(fig, cam, rect, ss, rects=None):
    """Primary rays over rect (x0, y0, x1, y1) at ss samples per pixel side.
    Returns depth t, normals (camera frame), primitive index (-1 = miss) and the ray directions."""
    x0, y0, x1, y1 = rect
    w, h = x1 - x0, y1 - y0
    dx, dy, dz = cam.ray_dirs(x0, y0, w, h, ss)
    H, W = dx.shape
    t = np.full((H, W), np.inf, dtype=np.float32)
    nx = np.zeros((H, W), dtype=np.float32)
    ny = np.zeros_like(nx)
    nz = np.zeros_like(nx)
    pid = np.full((H, W), -1, dtype=np.int16)
    zero = (0.0, 0.0, 0.0)
    if rects is None:
        rects = prim_rects(fig, cam)
    for k, (p, r) in enumerate(zip(fig.prims, rects)):
        if r is None:
            continue
        a0 = max(0, int(math.floor((r[0] - x0) * ss)))
        b0 = max(0, int(math.floor((r[1] - y0) * ss)))
        a1 = min(W, int(math.ceil((r[2] - x0) * ss)) + 1)
        b1 = min(H, int(math.ceil((r[3] - y0) * ss)) + 1)
        if a1 <= a0 or b1 <= b0:
            continue
        sl = (slice(b0, b1), slice(a0, a1))
        tk, nxk, nyk, nzk = _intersect(p, _cam_prim(p, cam), zero, (dx[sl], dy[sl], dz[sl]))
        closer = tk < t[sl]
        if not closer.any():
            continue
        t[sl] = np.where(closer, tk, t[sl])
        nx[sl] = np.where(closer, nxk, nx[sl])
        ny[sl] = np.where(closer, nyk, ny[sl])
        nz[sl] = np.where(closer, nzk, nz[sl])
        pid[sl] = np.where(closer, k, pid[sl])
    return t, (nx, ny, nz), pid, (dx, dy, dz)


def srgb_to_lin(c):
    return np.power(np.clip(c, 0, 1), 2.2)


def lin_to_srgb(c):
    return np.power(np.clip(c, 0, 1), 1 / 2.2)


def _pattern(mat, q, n_pix):
    """Albedo (linear) per hit pixel from the material and body-frame hit positions q (N, 3)."""
    base = srgb_to_lin(mat["albedo"]).astype(np.float32)
    alt = srgb_to_lin(mat["albedo2"]).astype(np.float32)
    ph = mat["phase"]
    sc = mat["scale"]
    x, y, z = q[:, 0], q[:, 1], q[:, 2]
    # Smooth low-frequency variation (folds, wear) from a few fixed sine waves.
    wob = (np.sin(x * 9.1 + y * 3.3 + z * 5.7 + ph[0]) + np.sin(x * 4.3 - z * 11.9 + ph[1]) * 0.7 +
           np.sin(y * 13.7 + z * 7.1 + ph[2]) * 0.5 + np.sin((x + z) * 31.0 + ph[3]) * 0.3) / 2.5
    shade = 1.0 + mat["noise"] * wob
    kind = mat["pattern"]
    if kind == "stripes":
        m = (np.sin(z * sc * 6.0 + ph[4]) > 0.2).astype(np.float32)
        col = base[None] * (1 - m[:, None]) + alt[None] * m[:, None]
    elif kind == "checks":
        m = ((np.sin(x * sc * 4 + ph[4]) > 0) ^ (np.sin(z * sc * 4 + ph[5]) > 0)).astype(np.float32) * 0.6
        col = base[None] * (1 - m[:, None]) + alt[None] * m[:, None]
    elif kind == "print":
        m = (np.sin(x * sc * 2.1 + ph[4]) * np.sin(z * sc * 1.7 + ph[5]) *
             np.sin(y * sc * 1.3 + ph[6]) > 0.25).astype(np.float32)
        col = base[None] * (1 - m[:, None]) + alt[None] * m[:, None]
    elif kind == "denim":
        fine = np.sin((x + z) * 900.0) * np.sin((x - z) * 700.0 + y * 800.0)
        col = base[None] * (1.0 + 0.08 * fine[:, None])
        shade = shade * (1.0 + 0.25 * np.clip(np.sin(z * 3.0 + ph[4]) - 0.6, 0, 1))  # fading
    elif kind == "skin":
        col = np.broadcast_to(base[None], (n_pix, 3)) * (1 + 0.03 * np.sin(x * 60 + z * 40 + ph[4]))[:, None]
    else:
        fine = np.sin(x * 350 + ph[5]) * np.sin(z * 410 + y * 220 + ph[6])
        col = base[None] * (1 + 0.06 * fine[:, None])
    return (col * shade[:, None]).astype(np.float32)


def sun_visibility(fig, cam, light, t, normals, pid, dirs, rect, ss):
    """1 where a lit surface point sees the sun past the figure's other parts, else 0 (self-shadowing:
    an arm across the chest, the head over the neck).  Each primitive is tested only on the pixels
    its shadow can reach: the projection of its bounding sphere swept away from the light across the
    figure."""
    H, W = pid.shape
    vis = np.ones((H, W), dtype=np.float32)
    L = cam.dir_world_to_cam(light.direction)
    ndl = normals[0] * L[0] + normals[1] * L[1] + normals[2] * L[2]
    lit = (pid >= 0) & (ndl > 0)
    if not lit.any():
        return vis
    tt = np.where(lit, t, 0.0).astype(np.float32)
    eps = 0.004  # metres: leave the surface before testing
    ox = dirs[0] * tt + normals[0] * eps
    oy = dirs[1] * tt + normals[1] * eps
    oz = dirs[2] * tt + normals[2] * eps
    lo, hi = _fig_bounds(fig)
    reach = float(np.linalg.norm(hi - lo))
    x0, y0 = rect[0], rect[1]
    blocked = np.zeros((H, W), dtype=bool)
    for p in fig.prims:
        if p.part == PART_FINGER:
            continue
        c, r = p.bound_sphere()
        far = c - light.direction * reach
        sr = _screen_rect(np.minimum(c, far) - r, np.maximum(c, far) + r, cam)
        if sr is None:
            a0, b0, a1, b1 = 0, 0, W, H
        else:
            a0 = max(0, int(math.floor((sr[0] - x0) * ss)))
            b0 = max(0, int(math.floor((sr[1] - y0) * ss)))
            a1 = min(W, int(math.ceil((sr[2] - x0) * ss)) + 1)
            b1 = min(H, int(math.ceil((sr[3] - y0) * ss)) + 1)
        if a1 <= a0 or b1 <= b0 or not lit[b0:b1, a0:a1].any():
            continue
        sl = (slice(b0, b1), slice(a0, a1))
        tk, _, _, _ = _intersect(p, _cam_prim(p, cam), (ox[sl], oy[sl], oz[sl]), (L[0], L[1], L[2]),
                                 want_normal=False)
        blocked[sl] |= np.isfinite(tk)
    vis[blocked & lit] = 0.0
    return vis


def ambient_occlusion(t, dirs, pid, cam, ss, radius_m=0.2, strength=1.0, samples=16):
    """Sky visibility of each hit pixel from the depth buffer (screen-space ambient occlusion): the
    share of points on a fixed spiral within radius_m (world, at the figure's depth) that lie in front
    of the pixel by more than a bias and less than a body's thickness. 1 = open sky. The torso beside an
    arm held across it, the armpit, the inside of a bent elbow and the neck under the chin darken, as
    on real people under overcast or indoor light, where the renderer's sky term alone leaves a sleeve
    in front of a same-coloured shirt without an edge."""
    H, W = pid.shape
    hit = pid >= 0
    if not hit.any():
        return np.ones((H, W), dtype=np.float32)
    far = np.float32(1e6)  # metres: the background, never in front of anything
    z = np.where(hit, t * dirs[2], far).astype(np.float32)
    z_fig = float(np.median(z[hit]))
    r_px = radius_m * cam.fx * ss / max(z_fig, 1e-3)
    if r_px < 1.0:
        return np.ones((H, W), dtype=np.float32)
    pad = int(math.ceil(r_px)) + 1
    zp = np.pad(z, pad, mode="constant", constant_values=far)
    bias, depth_range = 0.015, 0.35
    occluded = np.zeros((H, W), dtype=np.float32)
    golden = math.pi * (3.0 - math.sqrt(5.0))
    for k in range(samples):
        rho = r_px * math.sqrt((k + 0.5) / samples)
        du, dv = int(round(rho * math.cos(k * golden))), int(round(rho * math.sin(k * golden)))
        zs = zp[pad + dv:pad + dv + H, pad + du:pad + du + W]
        gap = z - zs
        occluded += ((gap > bias) & (gap < depth_range)).astype(np.float32)
    return np.where(hit, 1.0 - strength * occluded / samples, 1.0).astype(np.float32)


def _fig_bounds(fig):
    los, his = zip(*(p.aabb() for p in fig.prims))
    return np.min(los, axis=0), np.max(his, axis=0)


def shade(fig, cam, light, t, normals, pid, dirs, exposure, sun_vis=None, sky_vis=None):
    """Linear RGB (H, W, 3) and coverage (H, W) of a cast figure. sun_vis: 0 where the sun is blocked;
    sky_vis: the ambient occlusion (1 = open sky)."""
    hit = pid >= 0
    H, W = pid.shape
    rgb = np.zeros((H, W, 3), dtype=np.float32)
    if not hit.any():
        return rgb, hit.astype(np.float32)
    ids = pid[hit].astype(np.int64)
    tt = t[hit]
    pc = np.stack([dirs[0][hit] * tt, dirs[1][hit] * tt, dirs[2][hit] * tt], 1).astype(np.float64)
    n_cam = np.stack([normals[0][hit], normals[1][hit], normals[2][hit]], 1).astype(np.float64)
    pw = pc @ cam.R + cam.C
    nw = n_cam @ cam.R
    _blend_torso_normals(fig, ids, pw, nw)
    q = (pw - fig.T) @ fig.R
    # Material per pixel (cones switch material beyond their split fraction).
    prims = fig.prims
    mat_a = np.array([p.mat for p in prims])[ids]
    mat_b = np.array([p.mat2 for p in prims])[ids]
    splits = np.array([p.split for p in prims], dtype=np.float64)
    has_split = splits[ids] < 1.5
    mat = mat_a
    if has_split.any():
        A = np.array([p.a if p.kind == "cone" else np.zeros(3) for p in prims])
        B = np.array([p.b if p.kind == "cone" else np.ones(3) for p in prims])
        ba = (B - A)[ids]
        s = np.einsum("ij,ij->i", pw - A[ids], ba) / np.maximum(np.einsum("ij,ij->i", ba, ba), 1e-9)
        mat = np.where(has_split & (s > splits[ids]), mat_b, mat_a)
    albedo = np.zeros((len(ids), 3), dtype=np.float32)
    spec_k = np.zeros(len(ids), dtype=np.float32)
    for m in np.unique(mat):
        sel = mat == m
        albedo[sel] = _pattern(fig.mats[m], q[sel], int(sel.sum()))
        spec_k[sel] = fig.mats[m]["spec"]
    _face(fig, ids, pw, albedo)
    _cloth_folds(fig, mat, q, nw)
    L = light.direction
    ndl = np.clip(nw @ L, 0, None).astype(np.float32)
    if sun_vis is not None:
        ndl = ndl * sun_vis[hit]
    up = nw[:, 2].astype(np.float32)
    # Crude occlusion: surfaces facing down and the fingers' insides get less sky.
    parts = np.array([p.part for p in prims])[ids]
    occl = np.where(parts == PART_FINGER, 0.75, 1.0).astype(np.float32)
    if sky_vis is not None:
        occl = occl * sky_vis[hit]
    diffuse = (light.sun[None] * ndl[:, None] +
               light.sky[None] * (0.55 + 0.45 * up)[:, None] * occl[:, None] +
               light.ground[None] * (0.5 - 0.5 * up)[:, None] * occl[:, None])
    view = -pc / np.linalg.norm(pc, axis=1, keepdims=True)
    half = view @ cam.R + L
    half /= np.linalg.norm(half, axis=1, keepdims=True)
    spec = spec_k * np.power(np.clip(np.einsum("ij,ij->i", nw, half), 0, 1), 24).astype(np.float32)
    col = albedo * diffuse + spec[:, None] * light.sun[None]
    rgb[hit] = col * exposure
    return rgb, hit.astype(np.float32)


def _blend_torso_normals(fig, ids, pw, nw, sharpness=5.0):
    """Replace the normals on the torso ellipsoids by a weighted blend of all their normals (weights
    fall off with each ellipsoid's implicit value), hiding the creases where they intersect."""
    torso = [k for k, p in enumerate(fig.prims) if p.part == PART_TORSO]
    if len(torso) < 2:
        return
    sel = np.isin(ids, torso)
    if not sel.any():
        return
    p = pw[sel]
    acc = np.zeros_like(p)
    for k in torso:
        e = fig.prims[k]
        q = ((p - e.c) @ e.R) / e.r
        s = np.einsum("ij,ij->i", q, q)
        g = (q / e.r) @ e.R.T
        g /= np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-9)
        acc += g * np.exp(-sharpness * np.maximum(s - 1.0, 0.0))[:, None]
    # Push the normals toward the trunk's own axes (a superellipsoid's shading): flatter front, back and
    # sides with rounded edges instead of a ball's gradient.
    axes = fig.prims[torso[-1]].R
    local = acc @ axes
    local = np.sign(local) * np.abs(local) ** 0.75
    acc = local @ axes.T
    nw[sel] = acc / np.maximum(np.linalg.norm(acc, axis=1, keepdims=True), 1e-9)


_FOLD_WAVES = np.array([[0.3, 0.2, 38.0], [-0.25, 0.4, 27.0], [0.5, -0.3, 52.0], [9.0, 31.0, 6.0]])


def _cloth_folds(fig, mat, q, nw, strength=0.22):
    """Bump the normals of cloth (not skin or hair) with a few fixed waves in body coordinates: soft
    creases that move with the body."""
    cloth = np.array([fig.mats[m]["pattern"] not in ("skin",) and fig.mats[m]["spec"] < 0.1
                      for m in range(len(fig.mats))])
    sel = cloth[mat]
    if not sel.any():
        return
    p = q[sel]
    bump = np.zeros_like(p)
    for k in _FOLD_WAVES:
        bump += np.sin(p @ k)[:, None] * (k / np.linalg.norm(k))[None]
    bump = (bump @ fig.R.T) * strength / len(_FOLD_WAVES)
    n = nw[sel]
    bump -= n * np.einsum("ij,ij->i", bump, n)[:, None]  # keep it in the tangent plane
    n = n + bump
    nw[sel] = n / np.linalg.norm(n, axis=1, keepdims=True)


def _face(fig, ids, pw, albedo):
    """Eyes, brows and mouth painted on the head ellipsoid so faces are not blank up close."""
    heads = [k for k, p in enumerate(fig.prims) if p.part == PART_HEAD and p.kind == "ell"]
    if not heads:
        return
    k = heads[0]
    sel = ids == k
    if not sel.any():
        return
    p = fig.prims[k]
    q = ((pw[sel] - p.c) @ p.R) / p.r
    front = q[:, 1] > 0.55
    eye = front & (((np.abs(q[:, 0]) - 0.36) / 0.13) ** 2 + ((q[:, 2] - 0.12) / 0.07) ** 2 < 1)
    brow = front & (np.abs(np.abs(q[:, 0]) - 0.36) < 0.17) & (np.abs(q[:, 2] - 0.27) < 0.035)
    mouth = front & (np.abs(q[:, 0]) < 0.25) & (np.abs(q[:, 2] + 0.45) < 0.04)
    a = albedo[sel]
    a[eye] *= 0.25
    a[brow] *= 0.45
    a[mouth] *= np.array([0.65, 0.45, 0.45], dtype=np.float32)
    albedo[sel] = a


def downsample(arr, ss):
    if ss == 1:
        return arr
    h, w = arr.shape[0] // ss, arr.shape[1] // ss
    return arr.reshape(h, ss, w, ss, *arr.shape[2:]).mean(axis=(1, 3))


def render_figure(fig, cam, light, exposure, max_ss=4, target_px=220, self_shadow=True, occlusion=True):
    """Premultiplied linear RGB, coverage, the integer rect in cam's image and the coverage without
    furniture (what a person detector boxes), or None if off-screen."""
    rects = prim_rects(fig, cam)
    rect = figure_rect(fig, cam, rects)
    if rect is None:
        return None
    x0, y0, x1, y1 = rect
    # Supersample small figures so thin limbs get correct partial coverage (anti-aliasing).
    valid = np.array([r for r in rects if r is not None])
    height_px = valid[:, 3].max() - valid[:, 1].min()
    ss = int(np.clip(round(target_px / max(height_px, 1.0)), 1, max_ss))
    t, normals, pid, dirs = cast(fig, cam, rect, ss, rects)
    sun_vis = sun_visibility(fig, cam, light, t, normals, pid, dirs, rect, ss) if self_shadow else None
    sky_vis = ambient_occlusion(t, dirs, pid, cam, ss) if occlusion else None
    rgb, cov = shade(fig, cam, light, t, normals, pid, dirs, exposure, sun_vis, sky_vis)
    furniture = np.array([p.part == PART_FURNITURE for p in fig.prims] + [False])
    body_cov = cov * ~furniture[pid]  # pid -1 indexes the trailing False
    return downsample(rgb, ss), downsample(cov, ss), rect, downsample(body_cov, ss)


def ground_shadow(figs, cam, light_dir, ss=1, max_z=None):
    """Fraction of each pixel's ground point whose path toward light_dir is blocked by the figures.
    Fingers are skipped (sub-pixel in shadows); max_z keeps only primitives centred below that height
    (the contact shadow comes from the legs and feet)."""
    if light_dir[2] <= 0.05:
        return None, None
    boxes = []
    for fig in figs:
        for p in fig.prims:
            if p.part == PART_FINGER:
                continue
            c, r = p.bound_sphere()
            if max_z is not None and c[2] > max_z:
                continue
            g = c - light_dir * (c[2] / light_dir[2])
            spread = r / max(light_dir[2], 0.2) + 0.02
            lo = np.array([min(g[0], c[0]) - spread, min(g[1], c[1]) - spread, 0.0])
            hi = np.array([max(g[0], c[0]) + spread, max(g[1], c[1]) + spread, 0.0])
            sr = _screen_rect(lo, hi, cam)
            if sr is not None:
                boxes.append((p, sr))
    if not boxes:
        return None, None
    b = np.array([s for _, s in boxes])
    x0 = max(0, int(math.floor(b[:, 0].min())))
    y0 = max(0, int(math.floor(b[:, 1].min())))
    x1 = min(cam.width, int(math.ceil(b[:, 2].max())) + 1)
    y1 = min(cam.height, int(math.ceil(b[:, 3].max())) + 1)
    if x1 <= x0 or y1 <= y0:
        return None, None
    dx, dy, dz = cam.ray_dirs(x0, y0, x1 - x0, y1 - y0, ss)
    # World z of the ray direction: only rays going down reach the ground.
    dwz = dx * cam.R[0, 2] + dy * cam.R[1, 2] + dz * cam.R[2, 2]
    tg = np.where(dwz < -1e-4, -cam.height_m / np.minimum(dwz, -1e-4), np.inf).astype(np.float32)
    ground = np.isfinite(tg) & (tg < 500)
    tg = np.where(ground, tg, 0)
    ox, oy, oz = dx * tg, dy * tg, dz * tg
    L = cam.dir_world_to_cam(light_dir)
    blocked = np.zeros(dx.shape, dtype=bool)
    H, W = dx.shape
    for p, sr in boxes:
        a0 = max(0, int(math.floor((sr[0] - x0) * ss)))
        b0 = max(0, int(math.floor((sr[1] - y0) * ss)))
        a1 = min(W, int(math.ceil((sr[2] - x0) * ss)) + 1)
        b1 = min(H, int(math.ceil((sr[3] - y0) * ss)) + 1)
        if a1 <= a0 or b1 <= b0:
            continue
        sl = (slice(b0, b1), slice(a0, a1))
        tk, _, _, _ = _intersect(p, _cam_prim(p, cam), (ox[sl], oy[sl], oz[sl]), (L[0], L[1], L[2]),
                                 want_normal=False)
        blocked[sl] |= np.isfinite(tk)
    mask = downsample((blocked & ground).astype(np.float32), ss)
    return mask, (x0, y0, x1, y1)
