# Sourced by scripts/test.sh and scripts/fuzz.sh: the sanitizer runtime options they share (each keeps any
# the caller set). Clang's runtime needs llvm-symbolizer to name frames; without names the LeakSanitizer
# suppressions in tests/lsan.supp cannot match, so a known leak inside OpenImageIO would fail the run.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/tests/lsan.supp:print_suppressions=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
if [[ -z ${ASAN_SYMBOLIZER_PATH:-} ]]; then
  for s in /usr/lib/llvm-16/bin/llvm-symbolizer "$(command -v llvm-symbolizer || true)"; do
    if [[ -n $s && -x $s ]]; then export ASAN_SYMBOLIZER_PATH=$s; break; fi
  done
fi
