"""Analytic ray intersections for the three primitive shapes the figure is built from.

Every function takes a ray origin (ox, oy, oz: scalars or arrays) and unit directions (dx, dy, dz:
arrays of one shape) and returns (t, nx, ny, nz): the distance to the first hit in front of the origin
(np.inf where the ray misses) and the outward unit normal there.

- round cone: the convex hull of two spheres (centre a radius ra, centre b radius rb); chained along a
  limb with matching radii at the joints it gives tapered limbs with smooth, round joints.
- ellipsoid: centre c, axes = columns of rotation R, semi-axes r.
- box: centre c, axes = columns of R, half extents e.
"""
import numpy as np

_EPS = 1e-4


def _dot3(ax, ay, az, bx, by, bz):
    return ax * bx + ay * by + az * bz


def round_cone(ox, oy, oz, dx, dy, dz, a, b, ra, rb, want_normal=True):
    bax, bay, baz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    oax, oay, oaz = ox - a[0], oy - a[1], oz - a[2]
    obx, oby, obz = ox - b[0], oy - b[1], oz - b[2]
    rr = ra - rb
    m0 = bax * bax + bay * bay + baz * baz
    m1 = _dot3(bax, bay, baz, oax, oay, oaz)
    m2 = _dot3(bax, bay, baz, dx, dy, dz)
    m3 = _dot3(dx, dy, dz, oax, oay, oaz)
    m5 = _dot3(oax, oay, oaz, oax, oay, oaz)
    m6 = _dot3(obx, oby, obz, dx, dy, dz)
    m7 = _dot3(obx, oby, obz, obx, oby, obz)
    d2 = m0 - rr * rr
    k2 = d2 - m2 * m2
    k1 = d2 * m3 - m1 * m2 + m2 * rr * ra
    k0 = d2 * m5 - m1 * m1 + m1 * rr * ra * 2.0 - m0 * ra * ra
    h = k1 * k1 - k0 * k2
    with np.errstate(invalid="ignore", divide="ignore"):
        t_body = (-np.sqrt(np.maximum(h, 0.0)) - k1) / k2
        y = m1 - ra * rr + t_body * m2
        body = (h >= 0.0) & (y > 0.0) & (y < d2) & (t_body > _EPS)
        h1 = m3 * m3 - m5 + ra * ra
        h2 = m6 * m6 - m7 + rb * rb
        t1 = np.where(h1 > 0.0, -m3 - np.sqrt(np.maximum(h1, 0.0)), np.inf)
        t2 = np.where(h2 > 0.0, -m6 - np.sqrt(np.maximum(h2, 0.0)), np.inf)
    t1 = np.where(t1 > _EPS, t1, np.inf)
    t2 = np.where(t2 > _EPS, t2, np.inf)
    use2 = t2 < t1
    t_cap = np.where(use2, t2, t1)
    t = np.where(body, t_body, t_cap)
    if not want_normal:
        return t, None, None, None
    tt = np.where(np.isfinite(t), t, 0.0)
    px, py, pz = oax + tt * dx, oay + tt * dy, oaz + tt * dz
    # Body normal: d2 * (p - a) - ba * y; cap normals: from the cap centre.
    bnx, bny, bnz = d2 * px - bax * y, d2 * py - bay * y, d2 * pz - baz * y
    cnx = np.where(use2, px - bax, px)
    cny = np.where(use2, py - bay, py)
    cnz = np.where(use2, pz - baz, pz)
    nx = np.where(body, bnx, cnx)
    ny = np.where(body, bny, cny)
    nz = np.where(body, bnz, cnz)
    inv = 1.0 / np.maximum(np.sqrt(nx * nx + ny * ny + nz * nz), 1e-12)
    return t, nx * inv, ny * inv, nz * inv


def ellipsoid(ox, oy, oz, dx, dy, dz, c, R, r, want_normal=True):
    # Into the unit-sphere frame: local = R^T (x - c) / r.
    qx, qy, qz = ox - c[0], oy - c[1], oz - c[2]
    lo = [(R[0, k] * qx + R[1, k] * qy + R[2, k] * qz) / r[k] for k in range(3)]
    ld = [(R[0, k] * dx + R[1, k] * dy + R[2, k] * dz) / r[k] for k in range(3)]
    qa = ld[0] * ld[0] + ld[1] * ld[1] + ld[2] * ld[2]
    qb = lo[0] * ld[0] + lo[1] * ld[1] + lo[2] * ld[2]
    qc = lo[0] * lo[0] + lo[1] * lo[1] + lo[2] * lo[2] - 1.0
    h = qb * qb - qa * qc
    with np.errstate(invalid="ignore"):
        t = (-qb - np.sqrt(np.maximum(h, 0.0))) / qa
    t = np.where((h >= 0.0) & (t > _EPS), t, np.inf)
    if not want_normal:
        return t, None, None, None
    tt = np.where(np.isfinite(t), t, 0.0)
    g = [(lo[k] + tt * ld[k]) / r[k] for k in range(3)]
    nx = R[0, 0] * g[0] + R[0, 1] * g[1] + R[0, 2] * g[2]
    ny = R[1, 0] * g[0] + R[1, 1] * g[1] + R[1, 2] * g[2]
    nz = R[2, 0] * g[0] + R[2, 1] * g[1] + R[2, 2] * g[2]
    inv = 1.0 / np.maximum(np.sqrt(nx * nx + ny * ny + nz * nz), 1e-12)
    return t, nx * inv, ny * inv, nz * inv


def box(ox, oy, oz, dx, dy, dz, c, R, e, want_normal=True):
    qx, qy, qz = ox - c[0], oy - c[1], oz - c[2]
    tmin, tmax, axis, sign = None, None, None, None
    for k in range(3):
        lo = R[0, k] * qx + R[1, k] * qy + R[2, k] * qz
        ld = R[0, k] * dx + R[1, k] * dy + R[2, k] * dz
        ld = np.where(np.abs(ld) < 1e-9, 1e-9, ld)
        ta = (-e[k] - lo) / ld
        tb = (e[k] - lo) / ld
        near = np.minimum(ta, tb)
        far = np.maximum(ta, tb)
        if tmin is None:
            tmin, tmax = near, far
            axis = np.zeros(np.shape(near), dtype=np.int8)
            sign = -np.sign(ld)
        else:
            better = near > tmin
            tmin = np.where(better, near, tmin)
            axis = np.where(better, k, axis)
            sign = np.where(better, -np.sign(ld), sign)
            tmax = np.minimum(tmax, far)
    t = np.where((tmin <= tmax) & (tmin > _EPS), tmin, np.inf)
    if not want_normal:
        return t, None, None, None
    comps = []
    for row in range(3):
        comps.append(np.where(axis == 0, R[row, 0], np.where(axis == 1, R[row, 1], R[row, 2])) * sign)
    return t, comps[0], comps[1], comps[2]


def sd_round_cone(p, a, b, ra, rb):
    """Signed distance to a round cone (for tests)."""
    p, a, b = (np.asarray(v, dtype=np.float64) for v in (p, a, b))
    ba = b - a
    l2 = ba @ ba
    rr = ra - rb
    a2 = l2 - rr * rr
    il2 = 1.0 / l2
    pa = p - a
    y = pa @ ba
    z = y - l2
    xv = pa * l2 - np.outer(y, ba) if pa.ndim == 2 else pa * l2 - ba * y
    x2 = np.sum(xv * xv, axis=-1)
    y2 = y * y * l2
    z2 = z * z * l2
    k = np.sign(rr) * rr * rr * x2
    d_b = np.sqrt(x2 + z2) * il2 - rb
    d_a = np.sqrt(x2 + y2) * il2 - ra
    d_m = (np.sqrt(x2 * a2 * il2) + y * rr) * il2 - ra
    return np.where(np.sign(z) * a2 * z2 > k, d_b, np.where(np.sign(y) * a2 * y2 < k, d_a, d_m))
