#!/usr/bin/env bash
# Tress set-up: installs missing Debian packages, configures and builds a Release tree, then
#   render  - renders the default scene to out/ (EXR + PNG) and prints where they are
#   test    - runs the whole test suite with ctest and prints its summary
# Idempotent: when every package is present and the build is current it only re-runs the last step.
set -euo pipefail
mode=${1:-render}
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${TRESS_BUILD_DIR:-$root/build}

packages=(build-essential g++ cmake ninja-build pkg-config zlib1g-dev
  libembree-dev libopenimageio-dev openimageio-tools libopencolorio-dev libosd-dev
  libglm-dev libtbb-dev libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev libfmt-dev nlohmann-json3-dev python3-matplotlib)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "tress: installing ${missing[*]}"
  sudo_cmd=""; [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

if [ ! -f "$build/build.ninja" ]; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release
fi
cmake --build "$build" --parallel "$(nproc)"

case "$mode" in
  render)
    mkdir -p "$root/out"
    "$build/reyes/tress" render "$root/scenes/default.rib" \
      -o "$root/out/default.exr" -o "$root/out/default.png" --stats
    echo "tress: rendered $root/out/default.exr and $root/out/default.png"
    ;;
  test)
    cd "$build"
    ctest --output-on-failure --parallel "$(nproc)" --timeout 900
    ;;
  *)
    echo "usage: $0 render|test" >&2; exit 2 ;;
esac
