"""The body pose as image channels beside the person crop: one Gaussian per keypoint, drawn in the
crop's own pixels, so that a classifier (GViT's pixel graph: keypoints as extra node features) is told
where the arms and the hand are.

The keypoints are the frozen pose net's (pose_cache.py: frame pixels, continuous coordinates, score).
They are mapped through the same crop rectangle as the pixels (crop.crop_rect, stretched to the input
size), each map scaled by its keypoint's score (a keypoint the net is unsure of draws faintly; NaN
draws nothing). A mirrored crop mirrors the maps and swaps the left/right channels, so a mirrored arm
stays that arm."""
import numpy as np

from training.urgr_train.crop import crop_rect

DEFAULT_SIGMA = 1.5  # px of the classifier input: a keypoint covers about one 3x3 neighbourhood


def mirrored_order(names):
    """Index of each keypoint's mirror image (left_* <-> right_*; others themselves)."""
    position = {name: i for i, name in enumerate(names)}
    order = []
    for name in names:
        if name.startswith("left_"):
            order.append(position.get("right_" + name[len("left_"):], position[name]))
        elif name.startswith("right_"):
            order.append(position.get("left_" + name[len("right_"):], position[name]))
        else:
            order.append(position[name])
    return order


def keypoint_maps(keypoints, person_box, frame_size, size, a, names, flip=False, sigma=DEFAULT_SIGMA):
    """[K, size, size] float32 maps of `keypoints` ([K, 3]: x, y in frame pixels, score) in the crop of
    `person_box` (the crop rule with margin diag / a, clamped to `frame_size` = (width, height)),
    stretched to size x size; `flip`: the crop mirrored left-right, as the augmentation mirrors it."""
    keypoints = np.asarray(keypoints, dtype=np.float64)
    if keypoints.ndim != 2 or keypoints.shape[1] != 3 or len(keypoints) != len(names):
        raise ValueError(f"pose maps: keypoints must be [{len(names)}, 3], got {keypoints.shape}")
    x0, y0, w, h = crop_rect(person_box, frame_size[0], frame_size[1], a)
    u = (keypoints[:, 0] - x0) * size / w
    v = (keypoints[:, 1] - y0) * size / h
    score = keypoints[:, 2]
    if flip:
        u = size - u
        order = mirrored_order(names)
        u, v, score = u[order], v[order], score[order]
    centres = np.arange(size, dtype=np.float64) + 0.5
    maps = np.zeros((len(names), size, size), dtype=np.float32)
    for k in range(len(names)):
        if not (np.isfinite(u[k]) and np.isfinite(v[k]) and np.isfinite(score[k])) or score[k] <= 0:
            continue
        gx = np.exp(-0.5 * ((centres - u[k]) / sigma) ** 2)
        gy = np.exp(-0.5 * ((centres - v[k]) / sigma) ** 2)
        maps[k] = (score[k] * np.outer(gy, gx)).astype(np.float32)
    return maps
