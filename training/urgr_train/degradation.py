"""The paper's degradation J~ = F_compress(F_sharpen(F_smooth(J))) (section 3.3.1), with OpenCV calls
a C++ caller makes identically (same library, so the result is bit-exact):
  cv::GaussianBlur(J, S, {5,5}, 0, 0, cv::BORDER_DEFAULT)         // sigma 0: OpenCV's fixed 1-4-6-4-1 kernel
  cv::filter2D(S, P, -1, SHARPEN_KERNEL, {-1,-1}, 0, cv::BORDER_DEFAULT)   // saturating uint8
  cv::imencode(".jpg", P, buf, {cv::IMWRITE_JPEG_QUALITY, quality}); cv::imdecode(buf, cv::IMREAD_COLOR)
"""
import cv2
import numpy as np

GAUSSIAN_KSIZE = 5
SHARPEN_KERNEL = np.array([[0, -1, 0], [-1, 5, -1], [0, -1, 0]], dtype=np.float32)
DEFAULT_QUALITY = 20


def degrade(image, quality=DEFAULT_QUALITY):
    """Degrades a BGR uint8 image; quality is the JPEG quality 1..100."""
    if image is None or image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3 or image.size == 0:
        raise ValueError("degrade: expected a non-empty HxWx3 uint8 BGR image")
    quality = int(quality)
    if not 1 <= quality <= 100:
        raise ValueError(f"degrade: JPEG quality must be in 1..100, got {quality}")
    smoothed = cv2.GaussianBlur(image, (GAUSSIAN_KSIZE, GAUSSIAN_KSIZE), 0, borderType=cv2.BORDER_DEFAULT)
    sharpened = cv2.filter2D(smoothed, -1, SHARPEN_KERNEL, borderType=cv2.BORDER_DEFAULT)
    ok, encoded = cv2.imencode(".jpg", sharpened, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise RuntimeError("degrade: JPEG encoding failed")
    return cv2.imdecode(encoded, cv2.IMREAD_COLOR)


def description():
    """The degradation as recorded in sidecars."""
    return {"smooth": {"op": "GaussianBlur", "ksize": GAUSSIAN_KSIZE, "sigma": 0},
            "sharpen": {"op": "filter2D", "kernel": SHARPEN_KERNEL.astype(int).tolist()},
            "compress": {"op": "JPEG", "library": "OpenCV imencode/imdecode"}}
