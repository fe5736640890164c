#!/usr/bin/env bash
# The pipeline alone (dice + hide + filter, Surface "constant") on a 100,000-strand groom at
# 1920x1080, then on 200,000 strands at the same size to show how peak memory grows.
# Usage: tests/bench/pipeline_bench.sh [build-dir] [threads]
# STRANDS="100000 200000" picks the groom sizes; KEEP=dir writes the grooms, scenes and images
# there and keeps them (for profiling: perf record ... tress render dir/scene100000.rib). The
# wall time is the whole command's: it also counts process start-up (printed last) and writing
# the EXR, which time/load and time/render leave out.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
build=${1:-$root/build}
threads=${2:-0}
tress=$build/reyes/tress
if [[ -n "${KEEP:-}" ]]; then
  mkdir -p "$KEEP"
  work=$(cd "$KEEP" && pwd)
else
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
fi
for strands in ${STRANDS:-100000 200000}; do
  "$tress" groom -o "$work/hair$strands.rib" --strands $strands --style wavy --length 1.1 \
    --root-width 0.004 --tip-width 0.001 --seed 3 --sphere 1 --cap-angle 75 > /dev/null
  cat > "$work/scene$strands.rib" <<RIB
Format 1920 1080 1
PixelSamples 4 4
PixelFilter "gaussian" 2 2
ShadingRate 1
Projection "perspective" "fov" 30
Translate 0 -0.2 6
Rotate -12 1 0 0
WorldBegin
  Surface "constant"
  AttributeBegin
    Color [0.6 0.45 0.38]
    Sphere 0.98 -0.98 0.98 360
  AttributeEnd
  AttributeBegin
    Color [0.35 0.22 0.12]
    ReadArchive "hair$strands.rib"
  AttributeEnd
WorldEnd
RIB
  echo "== $strands strands, 1920x1080, constant shading, threads=${threads:-all}; $(uptime)"
  /usr/bin/time -f "wall %e s, peak RSS %M KB" "$tress" render "$work/scene$strands.rib" \
    -o "$work/out.exr" --threads "$threads" --stats --no-progress 2>&1 |
    grep -E "micropolygons|vertices shaded|pixel samples|peak|time/|wall|diced|culled" || true
done
# What a timed command pays outside time/load and time/render: loading the shared libraries
# (OpenImageIO and its dependencies) and their static initialisers, before main.
/usr/bin/time -f "process start-up (tress --help): wall %e s, user %U s, sys %S s" \
  "$tress" --help > /dev/null
