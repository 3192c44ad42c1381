"""What the session 12-13 diagnostics (ensemble_diag.py, tta_diag.py, fit_diag.py) print alike: accuracy
per distance bin, and the paired comparison of two readers of the same samples."""
import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from urgr_train.dataset import DISTANCE_BINS, distance_bin  # noqa: E402

BIN_HEADER = " / ".join(f"{low}-{high}" for low, high in DISTANCE_BINS) + " m"


def per_bin(correct, distances):
    """'86.2 / 85.4 / ...': percent of True in `correct` per DISTANCE_BINS bin of `distances`
    (0.0 for an empty bin), in bin order."""
    bins = [distance_bin(d) for d in distances]
    cells = []
    for low, high in DISTANCE_BINS:
        inside = [c for c, b in zip(correct, bins) if b == f"{low}-{high}"]
        cells.append(f"{100 * sum(inside) / max(1, len(inside)):.1f}")
    return " / ".join(cells)


def paired(better, base):
    """'+G / -L samples (z SE)': samples `better` gets right and `base` misses, and the other way round,
    with the sign test's z (under no difference, G ~ Binomial(G + L, 1/2))."""
    gained = sum(b and not a for b, a in zip(better, base))
    lost = sum(a and not b for b, a in zip(better, base))
    z = (gained - lost) / math.sqrt(gained + lost) if gained + lost else 0.0
    return f"+{gained} / -{lost} samples ({z:.1f} SE)"
