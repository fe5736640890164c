#!/usr/bin/env bash
# The lit frame of issue #5: 100,000 wavy strands (the groom of pipeline_bench.sh) on a head
# sphere at 1920x1080, PixelSamples 4x4, hair Bxdf and a PxrDiffuse head under the studio dome
# (scenes/assets/hdri/studio.exr) with shadows, mis, --light-samples 16 (16 light + 16 BSDF
# samples per vertex). Targets: under 45 s wall on 2 cores and under 2 GB. Prints the stage times
# of --stats (summed over threads: time/shading contains time/integrator, which contains
# time/shadow rays; time/hide and time/filter are the pipeline's) and /usr/bin/time's wall and
# peak RSS.
# Usage: tests/bench/lighting_bench.sh [build-dir] [threads]
#   STRANDS=20000 for a quicker run, SAMPLES=N for another --light-samples, KEEP=dir keeps the
#   scene and image there.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
# Absolute: the render runs from the work folder.
build=$(cd "${1:-$root/build}" && pwd)
threads=${2:-0}
tress=$build/reyes/tress
strands=${STRANDS:-100000}
samples=${SAMPLES:-16}
if [[ -n "${KEEP:-}" ]]; then
  work=$KEEP
  mkdir -p "$work"
else
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
fi
hair=$work/hair$strands.rib
[[ -f $hair ]] || "$tress" groom -o "$hair" --strands "$strands" --style wavy --length 1.1 \
  --root-width 0.004 --tip-width 0.001 --seed 3 --sphere 1 --cap-angle 75 > /dev/null
cat > "$work/lit$strands.rib" <<RIB
Format 1920 1080 1
PixelSamples 4 4
PixelFilter "gaussian" 2 2
ShadingRate 1
Projection "perspective" "fov" 30
Translate 0 -0.2 6
Rotate -12 1 0 0
WorldBegin
  AttributeBegin
    Rotate -90 1 0 0
    Light "PxrDomeLight" "studio" "string lightColorMap" "$root/scenes/assets/hdri/studio.exr"
  AttributeEnd
  AttributeBegin
    Bxdf "PxrDiffuse" "skin" "color diffuseColor" [0.6 0.45 0.38]
    Sphere 0.98 -0.98 0.98 360
  AttributeEnd
  AttributeBegin
    Color [0.35 0.22 0.12]
    Bxdf "hair" "brown" "color colorR" [0.9 0.8 0.7] "color colorTT" [0.8 0.5 0.3]
        "color colorTRT" [0.7 0.4 0.2] "float glint" [1.5]
    ReadArchive "hair$strands.rib"
  AttributeEnd
WorldEnd
RIB
echo "== $strands strands, 1920x1080, lit (studio dome, shadows, mis, --light-samples $samples)," \
  "threads=${threads/#0/all}"
cd "$work"
/usr/bin/time -f "wall %e s, peak RSS %M KB" "$tress" render "lit$strands.rib" -o "$work/lit.exr" \
  --threads "$threads" --light-samples "$samples" --stats --no-progress 2>&1 |
  grep -E "time/|shadow rays|vertices lit|max sample|peak|wall|micropolygons sampled|vertices shaded" ||
  true
