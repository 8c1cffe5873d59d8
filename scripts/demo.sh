#!/bin/bash
# The main job on the bundled sample: installs the dependencies, builds, then
#   photo (samples/photos/rusty_metal.png) -> material folder -> specular design sheet + object preview
#   -> a path-traced render of the material on a draped cloth.
# Everything lands in out/ (override with OUT=...).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup-deps.sh
./scripts/build.sh
OUT=${OUT:-out}
mkdir -p "$OUT"
mg=build/bin/matgraph
echo "== photo -> material"
"$mg" create samples/photos/rusty_metal.png -o "$OUT/rusty_metal.material"
echo "== material -> preview sheet and object preview"
"$mg" preview "$OUT/rusty_metal.material" -o "$OUT/sheet.png" --object "$OUT/object.png"
echo "== material -> path-traced render"
"$mg" render samples/scenes/cloth_studio.json --material "$OUT/rusty_metal.material" \
  -o "$OUT/render.exr" --png "$OUT/render.png" --width 384 --height 288 --spp 64 --quiet
echo "== done: $OUT/rusty_metal.material, $OUT/sheet.png, $OUT/object.png, $OUT/render.exr, $OUT/render.png"
