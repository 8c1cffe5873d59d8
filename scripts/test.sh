#!/bin/bash
# Installs the dependencies, builds, and runs every test (GoogleTest through ctest, pytest for Python).
# MATGRAPH_SANITIZE=1 runs the C++ tests under ASan+UBSan instead (Clang 16, in build-asan/, which also holds
# the libFuzzer targets that scripts/fuzz.sh runs).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup-deps.sh
./scripts/build.sh
if [[ "${MATGRAPH_SANITIZE:-0}" == 1 ]]; then dir=build-asan; else dir=build; fi
source scripts/sanitizer-env.sh
ctest --test-dir "$dir" --output-on-failure -j "$(nproc 2>/dev/null || echo 2)"
