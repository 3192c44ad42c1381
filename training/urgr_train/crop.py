"""The crop rule shared with the C++ core (the paper's rule): extend the person box by diag/a pixels on every
side (diag = the box diagonal), clamp to the frame, resize to the model input.
Integer rule (the C++ side does the same): x0 = floor(x - m), y0 = floor(y - m),
x1 = ceil(x + w + m), y1 = ceil(y + h + m), m = sqrt(w*w + h*h) / a, then clamp to [0, W] x [0, H]."""
import math

import cv2

DEFAULT_A = 6.5
# "runtime" is what the C++ core does (urgr::cropUser / ModelSidecar::makeBlob): area when the crop
# shrinks in both directions, else bilinear. "cubic" is the paper's bicubic-upscaling SR baseline.
RUNTIME_INTERPOLATION = "runtime"
INTERPOLATIONS = ("runtime", "area", "linear", "cubic")


def box_diagonal(person_box):
    _, _, w, h = person_box
    return math.sqrt(w * w + h * h)


def crop_rect(person_box, frame_width, frame_height, a=DEFAULT_A):
    """(x0, y0, width, height) of the crop in integer pixels; raises ValueError on a bad box/a or a
    box entirely outside the frame."""
    if not a > 0:
        raise ValueError(f"crop rule: a must be > 0, got {a}")
    if len(person_box) != 4:
        raise ValueError(f"crop rule: person_box must be [x, y, w, h], got {person_box}")
    x, y, w, h = (float(v) for v in person_box)
    if not (w > 0 and h > 0) or not all(math.isfinite(v) for v in (x, y, w, h)):
        raise ValueError(f"crop rule: person_box needs finite values and w, h > 0, got {person_box}")
    margin = math.sqrt(w * w + h * h) / a
    x0 = max(0, math.floor(x - margin))
    y0 = max(0, math.floor(y - margin))
    x1 = min(frame_width, math.ceil(x + w + margin))
    y1 = min(frame_height, math.ceil(y + h + margin))
    if x1 <= x0 or y1 <= y0:
        raise ValueError(f"crop rule: person_box {person_box} lies outside the {frame_width}x{frame_height} frame")
    return x0, y0, x1 - x0, y1 - y0


def resize(image, width, height, interpolation=RUNTIME_INTERPOLATION):
    """Stretch-resize to width x height with one of INTERPOLATIONS; no-op at the same size."""
    if interpolation not in INTERPOLATIONS:
        raise ValueError(f"resize: interpolation must be one of {INTERPOLATIONS}, got {interpolation!r}")
    if image.shape[1] == width and image.shape[0] == height:
        return image
    if interpolation == RUNTIME_INTERPOLATION:
        shrinking = image.shape[1] > width and image.shape[0] > height
        flag = cv2.INTER_AREA if shrinking else cv2.INTER_LINEAR
    else:
        flag = {"area": cv2.INTER_AREA, "linear": cv2.INTER_LINEAR, "cubic": cv2.INTER_CUBIC}[interpolation]
    return cv2.resize(image, (width, height), interpolation=flag)


def crop_person(image, person_box, width, height, a=DEFAULT_A, interpolation=RUNTIME_INTERPOLATION,
                origin=(0, 0), frame_size=None):
    """Crops `image` (HxWxC uint8) by the rule and stretch-resizes it to width x height.
    `image` may be a part of the frame (a crop cache region): `origin` is its top-left corner in the
    frame and `frame_size` (width, height) the frame's, which the rule clamps to."""
    if image is None or image.ndim < 2 or image.size == 0:
        raise ValueError("crop rule: empty image")
    frame_w, frame_h = frame_size if frame_size is not None else (image.shape[1], image.shape[0])
    x0, y0, w, h = crop_rect(person_box, frame_w, frame_h, a)
    x0, y0 = x0 - origin[0], y0 - origin[1]
    if x0 < 0 or y0 < 0 or x0 + w > image.shape[1] or y0 + h > image.shape[0]:
        raise ValueError(f"crop rule: the crop of {person_box} leaves the {image.shape[1]}x{image.shape[0]} "
                         f"region at {origin} of the frame")
    return resize(image[y0:y0 + h, x0:x0 + w], width, height, interpolation)


def box_iou(a, b):
    """Intersection over union of two [x, y, w, h] boxes (0 for empty ones)."""
    iw = max(0.0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    ih = max(0.0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    inter = iw * ih
    union = a[2] * a[3] + b[2] * b[3] - inter
    return inter / union if union > 0 else 0.0


# ---------------------------------------------------------------------------------------------
# The hand crop rule of the hand stage (hand locator -> hand classifier; training/README.md 'Hand
# stage'). The C++ core's urgr::handRegion / urgr::cropHand are the same.
# ---------------------------------------------------------------------------------------------
def round_half_up(value):
    """floor(v + 0.5): the same in C++ (std::floor) for every value, unlike Python's round()."""
    return math.floor(value + 0.5)


def hand_rect(centre, box_height, side_over_box_height):
    """(x0, y0, side, side): the square of side `side_over_box_height` x the person box height centred
    on `centre` (x, y) in frame pixels, in integer pixels; it may reach past the frame."""
    if not (box_height > 0 and side_over_box_height > 0) or not all(math.isfinite(v) for v in centre):
        raise ValueError(f"hand crop rule: needs a finite centre and box height > 0, got {centre}, {box_height}")
    side = max(1, round_half_up(side_over_box_height * box_height))
    return round_half_up(centre[0] - side / 2), round_half_up(centre[1] - side / 2), side, side


def crop_hand(image, rect, size, origin=(0, 0), frame_size=None):
    """The square `rect` of the frame, the part past the frame's edge filled by repeating its edge
    pixels, resized to size x size by the runtime rule. `image` may be a region of the frame at
    `origin` (a crop cache region) that holds every in-frame pixel of `rect`."""
    frame_w, frame_h = frame_size if frame_size is not None else (image.shape[1], image.shape[0])
    x0, y0, w, h = rect
    ix0, iy0 = max(0, x0), max(0, y0)
    ix1, iy1 = min(frame_w, x0 + w), min(frame_h, y0 + h)
    if ix1 <= ix0 or iy1 <= iy0:
        raise ValueError(f"hand crop rule: {rect} lies outside the {frame_w}x{frame_h} frame")
    rx0, ry0 = ix0 - origin[0], iy0 - origin[1]
    if rx0 < 0 or ry0 < 0 or rx0 + (ix1 - ix0) > image.shape[1] or ry0 + (iy1 - iy0) > image.shape[0]:
        raise ValueError(f"hand crop rule: {rect} leaves the {image.shape[1]}x{image.shape[0]} region at {origin}")
    inside = image[ry0:ry0 + (iy1 - iy0), rx0:rx0 + (ix1 - ix0)]
    padded = cv2.copyMakeBorder(inside, iy0 - y0, y0 + h - iy1, ix0 - x0, x0 + w - ix1, cv2.BORDER_REPLICATE)
    return resize(padded, size, size)
