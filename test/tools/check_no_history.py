#!/usr/bin/python3
"""Fails when a text file of the repository points at its development history or at a development
machine: a numbered work session or issue, a commit hash, or an absolute path into a machine's work,
root or home folders (the patterns are in PATTERNS below).
The product's files describe the product; how it came to be belongs in the git log.

  test/tools/check_no_history.py                  # every tracked (and new, not ignored) file of the repository
  test/tools/check_no_history.py --root DIR       # another checkout or a copy of one (no git needed)
  test/tools/check_no_history.py --paths F [F ...]  # only these files (relative to --root or absolute)

Prints `file:line: text` for each hit and exits 1 when there is any, else 0; the last line says how
many files were checked. Skipped: binary files (models, images, bags, videos, and anything with a NUL
byte in its first 8 KB) and this script itself, whose patterns would match themselves. Paths under
/tmp/ (used at run time) are not history and never match. Hashes are not matched at all, so sha256
values (`onnx_sha256`, `sha256`, `integrity` fields, PROVENANCE files) pass as they are.
What is allowed on purpose is in ALLOWED below, each with its reason.
"""
import argparse
import fnmatch
import os
import re
import subprocess
import sys

# What counts as a history or dev-machine reference. Case-insensitive.
PATTERNS = [
    ("session number", re.compile(r"\bsessions? [0-9]+\b", re.IGNORECASE)),
    ("issue number", re.compile(r"\bissues? #?[0-9]+\b", re.IGNORECASE)),
    ("issue reference", re.compile(r"\(issue [0-9]", re.IGNORECASE)),
    # An absolute path: not preceded by a name character, so `data/work/` or `x.work/` do not match
    # while `/work/...`, `file:///work/...` and `~/work/...` do.
    ("dev-machine path", re.compile(r"(?<![A-Za-z0-9_.-])/(?:work|root)/")),
    ("home-directory path", re.compile(r"(?<![A-Za-z0-9_.-])/home/[A-Za-z0-9._-]+/")),
    # A git commit: a full 40-digit hash (a sha256 is 64 digits, so it never matches), or a short one
    # named as a commit.
    ("commit hash", re.compile(r"(?<![0-9a-fA-F])[0-9a-f]{40}(?![0-9a-fA-F])")),
    ("commit reference", re.compile(r"\bcommits? [0-9a-f]{7,40}\b", re.IGNORECASE)),
]

# (path glob, line regex, reason): a hit on a line of a file matching the glob that also matches the
# line regex is allowed. Globs are fnmatch patterns on the path relative to the root ('*' also
# crosses '/', so models/*.json covers models/single_locator/*.json).
ALLOWED = [
    # An example calibration URL for a camera on the robot (a user's ROS_HOME), not a dev machine.
    ("config/camera.yaml", r"file:///home/robot/\.ros/camera_info/",
     "example camera_info_url on the robot"),
]

BINARY_EXTENSIONS = {
    ".onnx", ".pt", ".pth", ".npz", ".npy", ".pkl", ".bag", ".png", ".jpg", ".jpeg", ".bmp", ".gif",
    ".tif", ".tiff", ".webp", ".ppm", ".pgm", ".ico", ".avi", ".mp4", ".mkv", ".webm", ".pdf", ".gz",
    ".xz", ".bz2", ".zip", ".tar", ".so", ".a", ".o",
}

# Folders never walked when there is no git to list the files (build outputs, caches).
SKIPPED_DIRS = {".git", "__pycache__", "devel", "node_modules"}


def default_root():
    return os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__))))


def list_files(root):
    """Files git knows of (tracked, plus new ones that are not ignored); without git, a walk."""
    try:
        out = subprocess.run(["git", "-C", root, "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, check=True).stdout
        return sorted(set(p for p in out.decode("utf-8", "surrogateescape").split("\0") if p))
    except (OSError, subprocess.CalledProcessError):
        pass
    files = []
    for folder, dirs, names in os.walk(root):
        dirs[:] = sorted(d for d in dirs if d not in SKIPPED_DIRS and not d.startswith("build"))
        for name in names:
            files.append(os.path.relpath(os.path.join(folder, name), root))
    return sorted(files)


def is_binary(path, head):
    return os.path.splitext(path)[1].lower() in BINARY_EXTENSIONS or b"\0" in head


def allowed(rel, line):
    return any(fnmatch.fnmatchcase(rel, glob) and re.search(regex, line) for glob, regex, _ in ALLOWED)


def check_file(root, rel):
    """Hits of one file as (line number, pattern name, line); None when it is skipped."""
    path = rel if os.path.isabs(rel) else os.path.join(root, rel)
    if not os.path.isfile(path) or os.path.islink(path):
        return None  # deleted in the work tree, or a link (its target is checked where it lives)
    with open(path, "rb") as f:
        data = f.read()
    if is_binary(path, data[:8192]):
        return None
    text = data.decode("utf-8", "replace")
    shown = rel
    if os.path.isabs(rel) and os.path.realpath(path).startswith(root + os.sep):
        shown = os.path.relpath(os.path.realpath(path), root)
    hits = []
    for number, line in enumerate(text.splitlines(), 1):
        for name, pattern in PATTERNS:
            if pattern.search(line) and not allowed(shown, line):
                hits.append((number, name, line))
                break
    return shown, hits


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--root", default=default_root(),
                        help="repository root (default: the one holding this script)")
    parser.add_argument("--paths", nargs="+", metavar="FILE",
                        help="check only these files (relative to --root, or absolute)")
    args = parser.parse_args(argv)
    root = os.path.realpath(args.root)
    if not os.path.isdir(root):
        print("check_no_history: %s is not a folder" % root, file=sys.stderr)
        return 2
    me = os.path.realpath(__file__)
    candidates = args.paths if args.paths else list_files(root)
    checked = 0
    total = 0
    for rel in candidates:
        full = rel if os.path.isabs(rel) else os.path.join(root, rel)
        if os.path.realpath(full) == me:
            continue
        result = check_file(root, rel)
        if result is None:
            if args.paths and not os.path.isfile(full):
                print("check_no_history: %s: no such file" % rel, file=sys.stderr)
                return 2
            continue
        checked += 1
        shown, hits = result
        for number, name, line in hits:
            print("%s:%d: %s [%s]" % (shown, number, line.strip()[:200], name))
        total += len(hits)
    print("check_no_history: %d file%s checked, %d history reference%s%s" % (
        checked, "" if checked == 1 else "s", total, "" if total == 1 else "s", "" if total == 0 else " (see above)"))
    return 1 if total else 0


if __name__ == "__main__":
    sys.exit(main())
