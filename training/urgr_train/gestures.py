"""The gesture classes, read from include/urgr/common/gestures.def: the one list the C++ enum, the message
constants, the models' sidecars and the behaviour YAML are generated from or checked against."""
import collections
import os
import re

from .paths import REPO

GESTURES_DEF = os.path.join(REPO, "include", "urgr", "common", "gestures.def")

GestureEntry = collections.namedtuple("GestureEntry", "id name enumerator constant")

_LINE = re.compile(r"^URGR_GESTURE\(\s*(\d+)\s*,\s*([a-z_][a-z0-9_]*)\s*,\s*([A-Za-z_]\w*)\s*,\s*([A-Z_][A-Z0-9_]*)\s*\)$")


def read_gesture_list(path=GESTURES_DEF):
    """The entries of a gestures.def file in id order. Raises ValueError naming the file and line for
    anything but comments, blank lines and URGR_GESTURE(id, name, Enumerator, CONSTANT) lines, or
    when the ids do not count up from 0."""
    entries = []
    with open(path, encoding="utf-8") as f:
        for number, raw in enumerate(f, 1):
            line = raw.strip()
            if not line or line.startswith("//"):
                continue
            match = _LINE.match(line)
            if not match:
                raise ValueError(f"{path}:{number}: not a URGR_GESTURE(id, name, Enumerator, CONSTANT) line: {line}")
            entry = GestureEntry(int(match.group(1)), *match.group(2, 3, 4))
            if entry.id != len(entries):
                raise ValueError(f"{path}:{number}: id {entry.id}, expected {len(entries)} (ids count up from 0)")
            entries.append(entry)
    if not entries:
        raise ValueError(f"{path}: no gestures")
    return entries


GESTURE_ENTRIES = read_gesture_list()
GESTURES = [entry.name for entry in GESTURE_ENTRIES]
"""The gesture names in id order: none, pointing, thumbs_down, thumbs_up, stop, beckoning."""
