"""Webcam effects applied to a composed sRGB frame: exposure and white balance, defocus, motion blur,
shot/read noise, vignetting and JPEG compression.  The zoomed high-resolution pair gets the same
exposure and colour but only mild noise and no compression, as a good lens and sensor would give."""
import cv2
import numpy as np


def sample_params(rng, poor_light=False):
    p = {
        "gain": float(rng.uniform(0.75, 1.3)),
        "gamma": float(rng.uniform(0.85, 1.15)),
        "wb": rng.uniform(0.92, 1.08, 3).tolist(),
        "defocus": float(rng.uniform(0.3, 0.9)) if rng.random() < 0.4 else 0.0,
        "motion_len": float(rng.uniform(1.5, 4.5)) if rng.random() < 0.2 else 0.0,
        "motion_angle": float(rng.uniform(0, 180)),
        "shot": float(rng.uniform(0.0003, 0.003)),
        "read": float(rng.uniform(0.0, 0.012)),
        "vignette": float(rng.uniform(0.0, 0.35)),
        "jpeg": int(rng.integers(50, 96)),
        "noise_seed": int(rng.integers(0, 2 ** 31 - 1)),
    }
    if poor_light:
        p["gain"] *= float(rng.uniform(1.0, 1.5))  # auto-exposure pushes the gain, not all the way
        p["shot"] *= 6.0
        p["read"] += float(rng.uniform(0.012, 0.035))
    return p


def _motion_kernel(length, angle_deg):
    k = int(np.ceil(length)) | 1
    ker = np.zeros((k, k), dtype=np.float32)
    c = k // 2
    a = np.deg2rad(angle_deg)
    for s in np.linspace(-length / 2, length / 2, 4 * k):
        x, y = int(round(c + s * np.cos(a))), int(round(c + s * np.sin(a)))
        if 0 <= x < k and 0 <= y < k:
            ker[y, x] += 1
    return ker / ker.sum()


def apply(img, p, zoomed=False, zoom_factor=1.0):
    """img: sRGB float32 HxWx3 in [0,1] (RGB).  Returns uint8 RGB."""
    out = img * np.asarray(p["wb"], dtype=np.float32)[None, None]
    out = np.power(np.clip(out * p["gain"], 0, 1), p["gamma"])
    if not zoomed:
        if p["defocus"] > 0:
            out = cv2.GaussianBlur(out, (0, 0), p["defocus"])
        if p["motion_len"] > 0:
            out = cv2.filter2D(out, -1, _motion_kernel(p["motion_len"], p["motion_angle"]))
    else:
        # The zoomed lens sees the same shake magnified a little; keep it mild so the pair stays clean.
        if p["motion_len"] > 0:
            out = cv2.filter2D(out, -1, _motion_kernel(min(p["motion_len"] * 0.5, 3.0), p["motion_angle"]))
    h, w = out.shape[:2]
    if p["vignette"] > 0 and not zoomed:
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        r2 = ((xx - w / 2) / (w / 2)) ** 2 + ((yy - h / 2) / (h / 2)) ** 2
        out = out * (1 - p["vignette"] * 0.5 * r2)[..., None]
    scale = 0.25 if zoomed else 1.0
    sigma = np.sqrt(p["shot"] * np.clip(out, 0, 1) + p["read"] ** 2) * scale
    # cv2's generator is several times faster than numpy's here and is deterministic once seeded.
    noise = np.empty(out.shape, dtype=np.float32)
    cv2.setRNGSeed(p["noise_seed"] + (1 if zoomed else 0))
    cv2.randn(noise, 0.0, 1.0)
    out = out + noise * sigma
    u8 = (np.clip(out, 0, 1) * 255 + 0.5).astype(np.uint8)
    if not zoomed and p["jpeg"] < 95:
        ok, buf = cv2.imencode(".jpg", u8[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, p["jpeg"]])
        u8 = cv2.imdecode(buf, cv2.IMREAD_COLOR)[..., ::-1]
    return np.ascontiguousarray(u8)
