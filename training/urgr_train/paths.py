"""Paths written into sidecars and reports: relative to the repository when they lie inside it, so a
shipped sidecar names `runs/x/best.pt` or `data/synth` and never the folder of the machine it was
trained on; a path outside the repository is kept as the user gave it."""
import os

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def portable_path(path):
    if path is None:
        return None
    absolute = os.path.abspath(path)
    if os.path.commonpath([absolute, REPO]) == REPO:
        return os.path.relpath(absolute, REPO)
    return path
