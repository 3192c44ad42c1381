#!/usr/bin/env bash
# `make install` of the package into a scratch prefix holds what a user runs from an installed
# package: the nodes and tools, the Python nodes the launch files start, the launch files, the
# configuration, the shipped models with their manifest.
#   test/tools/check_install.sh BUILD_DIR
set -euo pipefail
build=$1
prefix=$(mktemp -d /tmp/urgr-install.XXXXXX)
trap 'rm -rf "$prefix"' EXIT
cmake --install "$build" --prefix "$prefix" > "$prefix.log" 2>&1 || { cat "$prefix.log"; rm -f "$prefix.log"; exit 1; }
rm -f "$prefix.log"
missing=0
for f in lib/urgr/urgr_node lib/urgr/camera_node lib/urgr/behavior_node lib/urgr/go1_sim_node lib/urgr/urgr_image \
         lib/urgr/urgr_eval lib/urgr/markers_node.py lib/urgr/demo_monitor.py lib/urgr/plot_report.py \
         lib/urgr/record_model_hash.py share/urgr/package.xml share/urgr/nodelet_plugins.xml \
         share/urgr/launch/urgr.launch share/urgr/launch/recognizer.launch share/urgr/launch/offline.launch \
         share/urgr/config/recognizer.yaml share/urgr/config/behavior.yaml share/urgr/models/recognizer.json; do
  if [[ ! -e $prefix/$f ]]; then echo "check_install: $f is not installed"; missing=1; fi
done
for f in lib/urgr/markers_node.py lib/urgr/demo_monitor.py lib/urgr/plot_report.py; do
  [[ -x $prefix/$f ]] || { echo "check_install: $f is not executable"; missing=1; }
done
# Every model the manifest names is installed beside it, with its sidecar.
for model in $(/usr/bin/python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(' '.join(v for k, v in d.items() if k.endswith('_model') and v))" "$prefix/share/urgr/models/recognizer.json"); do
  for f in "$model" "${model%.onnx}.json"; do
    [[ -f $prefix/share/urgr/models/$f ]] || { echo "check_install: models/$f (named by the manifest) is not installed"; missing=1; }
  done
done
((missing == 0)) && echo "check_install: the installed package is complete"
exit $missing
