"""Pinhole camera for the synthetic renderer.

World frame (right-handed): X to the camera's right, Y forward along the ground, Z up; the ground is
Z = 0 and the camera sits at (0, 0, height_m).  Camera frame is OpenCV's: x right, y down, z along the
optical axis.  Pixel (u, v) has its centre at (u + 0.5, v + 0.5) in continuous image coordinates, the
same convention cv2.resize(INTER_AREA) uses, so supersampled renders downsample without a shift.
"""
import math

import numpy as np


class Camera:
    def __init__(self, fx, fy, cx, cy, width, height, height_m, pitch_rad, roll_rad=0.0):
        self.fx, self.fy, self.cx, self.cy = float(fx), float(fy), float(cx), float(cy)
        self.width, self.height = int(width), int(height)
        self.height_m, self.pitch_rad, self.roll_rad = float(height_m), float(pitch_rad), float(roll_rad)
        cp, sp = math.cos(self.pitch_rad), math.sin(self.pitch_rad)
        forward = np.array([0.0, cp, sp])
        down = np.array([0.0, sp, -cp])
        right = np.array([1.0, 0.0, 0.0])
        cr, sr = math.cos(self.roll_rad), math.sin(self.roll_rad)
        x_axis = cr * right + sr * down
        y_axis = -sr * right + cr * down
        # Rows are the camera axes expressed in world coordinates: p_cam = R (p_world - C).
        self.R = np.stack([x_axis, y_axis, forward])
        self.C = np.array([0.0, 0.0, self.height_m])

    @staticmethod
    def from_fov(fov_h_deg, width, height, height_m, pitch_rad, roll_rad=0.0, cx=None, cy=None):
        fx = (width / 2.0) / math.tan(math.radians(fov_h_deg) / 2.0)
        return Camera(fx, fx, width / 2.0 if cx is None else cx, height / 2.0 if cy is None else cy,
                      width, height, height_m, pitch_rad, roll_rad)

    def zoomed_to(self, x0, y0, w, h, out_w, out_h):
        """The camera that sees pixel rectangle (x0, y0, w, h) of this one on an out_w x out_h sensor:
        the same position and orientation through a longer lens (anisotropic if the aspect differs,
        which equals an isotropic zoom followed by the crop rule's stretch resize)."""
        sx, sy = out_w / float(w), out_h / float(h)
        return Camera(self.fx * sx, self.fy * sy, (self.cx - x0) * sx, (self.cy - y0) * sy,
                      out_w, out_h, self.height_m, self.pitch_rad, self.roll_rad)

    def world_to_cam(self, p):
        return (np.asarray(p, dtype=np.float64) - self.C) @ self.R.T

    def dir_world_to_cam(self, d):
        return np.asarray(d, dtype=np.float64) @ self.R.T

    def project_cam(self, pc):
        pc = np.asarray(pc, dtype=np.float64)
        z = np.maximum(pc[..., 2], 1e-6)
        return np.stack([self.fx * pc[..., 0] / z + self.cx, self.fy * pc[..., 1] / z + self.cy], axis=-1)

    def project_world(self, p):
        return self.project_cam(self.world_to_cam(p))

    def horizon_row(self):
        """Image row of the horizon at the image centre column (roll ignored)."""
        return self.cy + self.fy * math.tan(self.pitch_rad)

    def ray_dirs(self, u0, v0, w, h, ss):
        """Unit ray directions (camera frame) through the sample centres of a patch whose top-left pixel
        is (u0, v0), w x h pixels, sampled ss x ss times per pixel.  Returns three (h*ss, w*ss) arrays."""
        us = u0 + (np.arange(w * ss, dtype=np.float32) + 0.5) / ss
        vs = v0 + (np.arange(h * ss, dtype=np.float32) + 0.5) / ss
        x = (us - self.cx) / self.fx
        y = (vs - self.cy) / self.fy
        dx = np.broadcast_to(x[None, :], (h * ss, w * ss))
        dy = np.broadcast_to(y[:, None], (h * ss, w * ss))
        inv = 1.0 / np.sqrt(dx * dx + dy * dy + 1.0)
        return (dx * inv).astype(np.float32), (dy * inv).astype(np.float32), inv.astype(np.float32)

    def label(self):
        return {"fx": round(self.fx, 4), "fy": round(self.fy, 4), "cx": round(self.cx, 4),
                "cy": round(self.cy, 4), "width": self.width, "height": self.height,
                "height_m": round(self.height_m, 4), "pitch_rad": round(self.pitch_rad, 6),
                "roll_rad": round(self.roll_rad, 6)}
