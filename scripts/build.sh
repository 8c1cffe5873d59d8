#!/bin/bash
# Configures and builds matgraph. Usage: scripts/build.sh [BUILD_DIR] [extra cmake args...]
# MATGRAPH_SANITIZE=1 builds with Clang 16 and ASan+UBSan, the tests and the libFuzzer targets together
# (into build-asan by default, without Python and benchmarks): one instrumented build serves both CI steps.
# MATGRAPH_BUILD_TARGETS="a b" builds only those targets.
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ "${MATGRAPH_SANITIZE:-0}" == 1 ]]; then
  dir=${1:-build-asan}
  # Line tables are all the sanitizers' reports need, and full debug info is much of the compile time.
  extra=(-DCMAKE_CXX_COMPILER=clang++-16 -DMATGRAPH_SANITIZE=ON -DMATGRAPH_BUILD_FUZZ=ON -DMATGRAPH_BUILD_PYTHON=OFF
         -DMATGRAPH_BUILD_BENCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo
         "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -gline-tables-only -DNDEBUG")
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
# The studio's page (studio/web, served by `matgraph serve`): rebuilt when missing or older than its sources.
web=studio/web
if [[ ! -f $web/dist/index.html ]] ||
   [[ -n $(find $web/src $web/index.html $web/package.json $web/package-lock.json $web/vite.config.js \
           -newer $web/dist/index.html 2>/dev/null | head -1) ]]; then
  if command -v npm >/dev/null 2>&1; then
    (cd $web && { [[ -d node_modules && node_modules/.package-lock.json -nt package-lock.json ]] || npm ci --no-audit --no-fund; } &&
     npm run build)
  else
    echo "build.sh: npm not found (scripts/setup-deps.sh installs it): the studio page is not built" >&2
  fi
fi
cmake -S . -B "$dir" -G Ninja -DMATGRAPH_PYTHON=/usr/bin/python3 "${extra[@]}" "$@"
targets=()
for t in ${MATGRAPH_BUILD_TARGETS:-}; do targets+=(--target "$t"); done
cmake --build "$dir" -j "$jobs" "${targets[@]}"
