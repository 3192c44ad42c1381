#!/usr/bin/python3
"""The core's groups stay layered: a header or source of one group of include/urgr/ and src/core/
includes only its own group's headers and those of the groups below it (LAYERS). A lower group that
reached up (the behaviour including perception, the model files including the recognizer) would
tie the parts a lab replaces to the parts it keeps.

  test/tools/check_include_layers.py [--root REPO]
Exit 1 listing every include that crosses a layer, a file of the core outside the groups, or a
header its group's umbrella header (include/urgr/<group>.hpp) leaves out."""
import argparse
import os
import re
import sys

# group -> the groups it may include besides itself
LAYERS = {
    "common": set(),
    "models": {"common"},
    "robot": {"common"},
    "perception": {"common", "models"},
    "behavior": {"common", "robot"},
    "data": {"common", "models", "perception", "behavior", "robot"},
}
INCLUDE = re.compile(r'^\s*#\s*include\s+"urgr/([^"/]+)/[^"]+"', re.M)
ANY_CORE_INCLUDE = re.compile(r'^\s*#\s*include\s+"urgr/([^"]+)"', re.M)


def group_of(path, top):
    parts = os.path.relpath(path, top).split(os.sep)
    return parts[0] if len(parts) > 1 else None


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
    args = parser.parse_args()
    problems, checked = [], 0
    for top in (os.path.join(args.root, "include", "urgr"), os.path.join(args.root, "src", "core")):
        for folder, _, names in os.walk(top):
            for name in sorted(names):
                if not name.endswith((".hpp", ".cpp", ".def", ".h")):
                    continue
                path = os.path.join(folder, name)
                rel = os.path.relpath(path, args.root)
                group = group_of(path, top)
                if group is None:
                    if top.endswith("urgr") and name.endswith(".hpp") and name[:-4] in LAYERS:
                        group = name[:-4]  # the group's umbrella header (include/urgr/<group>.hpp)
                    else:
                        problems.append("%s: outside the groups (%s)" % (rel, ", ".join(LAYERS)))
                        continue
                if group not in LAYERS:
                    problems.append("%s: unknown group %r (known: %s)" % (rel, group, ", ".join(LAYERS)))
                    continue
                checked += 1
                text = open(path, encoding="utf-8").read()
                targets = INCLUDE.findall(text)
                for target in ANY_CORE_INCLUDE.findall(text):
                    if "/" in target:
                        continue
                    if target.endswith(".hpp") and target[:-4] in LAYERS:
                        targets.append(target[:-4])  # a group's umbrella header
                    else:
                        problems.append('%s: includes "urgr/%s", outside the groups' % (rel, target))
                for target in targets:
                    if target != group and target not in LAYERS.get(group, ()):
                        problems.append('%s (%s) includes a header of %s' % (rel, group, target))
    # Each group's umbrella header includes every header of its group.
    for group in LAYERS:
        umbrella = os.path.join(args.root, "include", "urgr", group + ".hpp")
        folder = os.path.join(args.root, "include", "urgr", group)
        if not os.path.isdir(folder):
            continue
        text = open(umbrella, encoding="utf-8").read() if os.path.exists(umbrella) else ""
        for name in sorted(os.listdir(folder)):
            if name.endswith(".hpp") and f'#include "urgr/{group}/{name}"' not in text:
                problems.append(f"include/urgr/{group}.hpp does not include urgr/{group}/{name}")
    for p in problems:
        print("check_include_layers: " + p)
    print("check_include_layers: %d files checked, %d problems" % (checked, len(problems)))
    return 1 if problems or checked == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
