#!/bin/bash
# What glTF and MaterialX lose against Eq. 3: makes the sample materials (the single-photo flow on the
# bundled photo, every material of samples/effects, and the six shared texture sets imported when
# /work/shared/textures exists), exports each, and appends the per-class fit errors to
# bench/results/export_fit.csv; then charts them (docs/charts/export_fit.png).
# Usage: bench/export_fit.sh [BUILD_DIR (build)] [TEXTURES_DIR (/work/shared/textures)]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
textures=${2:-/work/shared/textures}
mg="$build/bin/matgraph"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
csv=bench/results/export_fit.csv
rm -f "$csv"
"$mg" create samples/photos/rusty_metal.png -o "$work/rusty_metal_photo.material" --quiet >/dev/null
for g in samples/effects/*.json; do
  name=$(basename "$g" .json)
  # A copy of the graph without its preview nodes, saving every material_assemble node.
  /usr/bin/python3 - "$g" "$work" "$name" <<'PY'
import json, sys
g = json.load(open(sys.argv[1])); work, name = sys.argv[2], sys.argv[3]
nodes = g["nodes"]
for k in [k for k, n in nodes.items() if n["type"] in ("preview_sheet", "object_preview")]:
    del nodes[k]
g["outputs"] = {}
for k in [k for k, n in nodes.items() if n["type"] == "material_assemble"]:
    nodes["save_" + k] = {"type": "save_material", "inputs": {"material": k + ".material"},
                          "params": {"dir": f"{work}/{name}_{k}.material"}}
    g["outputs"]["save_" + k] = "save_" + k + ".dir"
json.dump(g, open(f"{work}/{name}.json", "w"))
PY
  "$mg" run "$work/$name.json" --quiet >/dev/null
done
if [[ -d "$textures" ]]; then
  for d in "$textures"/*/; do
    s=$(basename "$d")
    "$mg" import "$d" -o "$work/${s}_import.material" >/dev/null
  done
fi
for m in "$work"/*.material; do
  "$mg" export "$m" -o "$work/out/$(basename "$m" .material).gltf" --fit-csv "$csv" >/dev/null
done
echo "wrote $csv ($(($(wc -l <"$csv") - 1)) texel classes)"
/usr/bin/python3 bench/plot_export_fit.py "$csv" docs/charts/export_fit.png
