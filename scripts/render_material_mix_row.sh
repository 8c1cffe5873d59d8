#!/bin/bash
# Runs samples/effects/material_mix.json and draws each mixed material's specular design sheet with the CLI's
# preview, then the row of sheets (weights 0, 0.25, 0.5, 0.75, 1) into docs/effects/material_mix_row.png.
# Usage: scripts/render_material_mix_row.sh [BUILD_DIR (default build)]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-build}/bin/matgraph
"$bin" run samples/effects/material_mix.json
sheets=()
for w in 000 025 050 075 100; do
  "$bin" preview "out/material_mix/weight_$w" -o "docs/effects/material_mix_${w}_sheet.png" \
    --object "docs/effects/material_mix_${w}_object.png" --size 256
  sheets+=("docs/effects/material_mix_${w}_sheet.png")
done
oiiotool "${sheets[@]}" --mosaic 5x1 --resize 1600x0 -o docs/effects/material_mix_row.png
echo "wrote docs/effects/material_mix_row.png"
