"""Pixels <-> tensors exactly as the sidecars describe them, and the Canny edge input of HQ-Net,
which is computed outside the graph (OpenCV DNN has no Canny):
  grey = cvtColor(crop, BGR2GRAY); blurred = GaussianBlur(grey, Size(0,0), 1.4)  (ksize from sigma: 9);
  edges = Canny(blurred, 0.1*255, 0.3*255, apertureSize 3, L2gradient false) / 255  -> {0, 1}
where `crop` is the HQ-Net input crop after resizing (the uint8 image that is normalised)."""
import cv2
import numpy as np
import torch

COLOR_ORDER = "BGR"
SCALE = 1.0 / 255.0
MEAN = 0.5
STD = 0.5
CANNY = {"input": "edges", "source": "BGR2GRAY of the resized uint8 input crop", "gaussian_ksize": 0,
         "gaussian_sigma": 1.4, "low": 0.1, "high": 0.3, "threshold_scale": 255.0, "aperture": 3,
         "l2_gradient": False, "output_scale": 1.0 / 255.0}


def canny_edges(image):
    """HxWx3 uint8 BGR -> HxW float32 edge map in {0, 1}."""
    grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    k = CANNY["gaussian_ksize"]  # 0: OpenCV derives it from sigma, as urgr::SuperResolver does
    blurred = cv2.GaussianBlur(grey, (k, k), CANNY["gaussian_sigma"])
    edges = cv2.Canny(blurred, CANNY["low"] * CANNY["threshold_scale"], CANNY["high"] * CANNY["threshold_scale"],
                      apertureSize=CANNY["aperture"], L2gradient=CANNY["l2_gradient"])
    return edges.astype(np.float32) * CANNY["output_scale"]


def to_tensor(image):
    """HxWx3 uint8 BGR -> 3xHxW float tensor, (pixel * scale - mean) / std."""
    return torch.from_numpy(((image.astype(np.float32) * SCALE - MEAN) / STD).transpose(2, 0, 1).copy())


def to_pixels(tensor):
    """Inverse of to_tensor for a model output [..., 3, H, W]: round and clamp to uint8 values, as
    the C++ side does before the next net (returned as float tensor of 0..255)."""
    return ((tensor * STD + MEAN) / SCALE).round().clamp(0, 255)


def requantise(tensor):
    """A model output in input normalisation, passed through uint8 pixels and back."""
    return (to_pixels(tensor) * SCALE - MEAN) / STD


def to_image(tensor):
    """3xHxW tensor in input normalisation -> HxWx3 uint8 BGR."""
    return to_pixels(tensor.detach().cpu()).numpy().astype(np.uint8).transpose(1, 2, 0).copy()
