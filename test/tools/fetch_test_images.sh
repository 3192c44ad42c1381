#!/usr/bin/env bash
# Copies the real photos of people used by the detector tests out of Debian packages into DEST:
#   astronaut.png (Eileen Collins, NASA, public domain) and camera.png (CC0, Lav Varshney) from
#   python3-skimage's data folder, vtest.avi (real pedestrians, 768x576) and two people-free street
#   photos used as render backgrounds (leuvenA.jpg, building.jpg) from opencv-doc.
# They are not committed: the tests take them from the installed packages (scripts/install_deps.sh).
# Where a package is not installed, its .deb is fetched with `apt-get download` (no root needed)
# into ${URGR_CACHE:-~/.cache/urgr}/debs and unpacked there.
#   test/tools/fetch_test_images.sh DEST
set -euo pipefail
dest=${1:?usage: fetch_test_images.sh DEST}
mkdir -p "$dest"
cache=${URGR_CACHE:-$HOME/.cache/urgr}/debs

# from_package PACKAGE PATH_IN_PACKAGE -> prints a readable path of that file
from_package() {
  local pkg=$1 file=$2
  if [[ -r "$file" ]]; then echo "$file"; return; fi
  local root="$cache/$pkg"
  if [[ ! -r "$root$file" ]]; then
    mkdir -p "$cache"
    (cd "$cache" && rm -f "${pkg}"_*.deb && apt-get download -qq "$pkg" >/dev/null) ||
      { echo "fetch_test_images: $file missing and 'apt-get download $pkg' failed; run scripts/install_deps.sh" >&2; exit 1; }
    rm -rf "$root" && dpkg-deb -x "$cache/${pkg}"_*.deb "$root"
  fi
  [[ -r "$root$file" ]] || { echo "fetch_test_images: $pkg has no $file" >&2; exit 1; }
  echo "$root$file"
}

skimage_data=/usr/lib/python3/dist-packages/skimage/data
for name in astronaut.png camera.png; do
  cp -f "$(from_package python3-skimage "$skimage_data/$name")" "$dest/$name"
done
for name in vtest.avi leuvenA.jpg building.jpg; do
  cp -f "$(from_package opencv-doc "/usr/share/doc/opencv-doc/examples/data/$name")" "$dest/$name"
done
echo "fetch_test_images: astronaut.png camera.png vtest.avi leuvenA.jpg building.jpg in $dest"
