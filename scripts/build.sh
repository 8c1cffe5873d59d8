#!/bin/bash
# Configures and builds matgraph. Usage: scripts/build.sh [BUILD_DIR] [extra cmake args...]
# MATGRAPH_SANITIZE=1 builds with ASan+UBSan (into build-asan by default, without Python and benchmarks).
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ "${MATGRAPH_SANITIZE:-0}" == 1 ]]; then
  dir=${1:-build-asan}
  extra=(-DMATGRAPH_SANITIZE=ON -DMATGRAPH_BUILD_PYTHON=OFF -DMATGRAPH_BUILD_BENCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo)
else
  dir=${1:-build}
  extra=(-DCMAKE_BUILD_TYPE=Release)
fi
shift || true
jobs=$(nproc 2>/dev/null || echo 2)
# ccache, where installed, makes rebuilds in other clones of the repository (worktrees, CI) cheap: paths
# under the repository root are hashed relative to it.
if command -v ccache >/dev/null 2>&1; then
  export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$PWD}"
  extra+=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
cmake -S . -B "$dir" -G Ninja -DMATGRAPH_PYTHON=/usr/bin/python3 "${extra[@]}" "$@"
cmake --build "$dir" -j "$jobs"
