#!/usr/bin/python3
"""Record a model file's sha256 in its sidecar, after a deliberate retrain or re-export.

Every urgr program refuses to load a model whose bytes do not hash to the sidecar's "onnx_sha256"
(a corrupted, truncated or swapped file would otherwise load and answer wrongly without a word).
The export scripts write the hash themselves; this is for a file changed by other means.

  scripts/record_model_hash.py models/hand_locator.onnx [MORE.onnx ...]   # rewrites models/hand_locator.json
  scripts/record_model_hash.py --check models/*.onnx                      # exit 1 on any mismatch, writes nothing

Only the "onnx_sha256" field changes; the rest of the sidecar is kept as it is.
"""
import argparse
import hashlib
import json
import os
import sys


def sha256_of(path):
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def sidecar_of(onnx_path):
    return os.path.splitext(onnx_path)[0] + ".json"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("models", nargs="+", help="ONNX files; each sidecar is the .json beside it")
    parser.add_argument("--check", action="store_true", help="only compare; exit 1 if any file does not match")
    args = parser.parse_args(argv)
    mismatches = 0
    for onnx_path in args.models:
        sidecar_path = sidecar_of(onnx_path)
        if not os.path.isfile(onnx_path):
            sys.exit(f"record_model_hash: {onnx_path}: not a regular file")
        try:
            with open(sidecar_path) as f:
                sidecar = json.load(f)
        except (OSError, ValueError) as e:
            sys.exit(f"record_model_hash: {sidecar_path}: {e}")
        if not isinstance(sidecar, dict) or sidecar.get("format") != "urgr-model-sidecar":
            sys.exit(f"record_model_hash: {sidecar_path}: not an urgr model sidecar")
        actual = sha256_of(onnx_path)
        recorded = sidecar.get("onnx_sha256", "")
        if actual == recorded:
            print(f"{onnx_path}: matches {sidecar_path}")
            continue
        if args.check:
            print(f"{onnx_path}: sha256 {actual}, {sidecar_path} records {recorded or 'nothing'}")
            mismatches += 1
            continue
        sidecar["onnx_sha256"] = actual
        tmp = sidecar_path + ".tmp"
        with open(tmp, "w") as f:
            json.dump(sidecar, f, indent=2)
            f.write("\n")
        os.replace(tmp, sidecar_path)
        print(f"{onnx_path}: recorded sha256 {actual} in {sidecar_path} (was {recorded or 'nothing'})")
    return 1 if mismatches else 0


if __name__ == "__main__":
    sys.exit(main())
