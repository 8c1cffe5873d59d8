#!/bin/bash
# Installs every build, test and sample dependency of matgraph from Debian 12's archive.
# Idempotent: running it again installs nothing new. Needs root (or sudo).
set -euo pipefail
SUDO=""
if [[ $(id -u) != 0 ]]; then SUDO="sudo"; fi
PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libopenimageio-dev openimageio-tools libopencolorio-dev libopenexr-dev libimath-dev
  libglm-dev libembree-dev libtbb-dev libtinyobjloader-dev
  libgtest-dev libgmock-dev nlohmann-json3-dev pybind11-dev
  python3 python3-dev python3-numpy python3-pytest python3-matplotlib python3-mypy python3-tqdm python3-distributed python3-dask
  clang-16 libclang-rt-16-dev libfuzzer-16-dev llvm-16
  libcpp-httplib-dev chromium
)
# Node.js and npm: Debian's packages, unless a Node.js with its own npm is already installed (NodeSource's
# nodejs bundles npm and conflicts with Debian's npm package, so asking apt for both would fail).
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  PACKAGES+=(nodejs npm)
fi
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if (( ${#missing[@]} )); then
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -q
  $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
# Khronos' glTF-Validator for the export tests, pinned by tests/interchange/package-lock.json.
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [[ ! -d "$repo/tests/interchange/node_modules/gltf-validator" ]]; then
  (cd "$repo/tests/interchange" && npm ci --no-audit --no-fund)
fi
echo "matgraph dependencies: all installed"
