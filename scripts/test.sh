#!/bin/bash
# Installs the dependencies, builds, and runs every test (GoogleTest through ctest, pytest for Python).
# MATGRAPH_SANITIZE=1 runs the C++ tests under ASan+UBSan instead.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup-deps.sh
./scripts/build.sh
if [[ "${MATGRAPH_SANITIZE:-0}" == 1 ]]; then dir=build-asan; else dir=build; fi
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/tests/lsan.supp:print_suppressions=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
ctest --test-dir "$dir" --output-on-failure -j "$(nproc 2>/dev/null || echo 2)"
