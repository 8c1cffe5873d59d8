#!/bin/bash
# Builds the libFuzzer targets of tests/fuzz (Clang 16, ASan + UBSan: the instrumented build of
# `MATGRAPH_SANITIZE=1 scripts/build.sh`, in build-asan/) and runs each for SECONDS (default 30).
# Usage: scripts/fuzz.sh [SECONDS] [TARGET...]
# Seeds: tests/fuzz/seeds/<target>/ plus files from samples/ (graphs, scenes, the lights file) and small
# images made from the sample photo. The growing corpus stays in build-asan/corpus/<target>/; crashes land
# in build-asan/crashes/<target>/. Prints one line per target (executions, coverage, corpus) and writes them
# to build-asan/fuzz_summary.csv. Exits non-zero when any target crashes, leaks or times out.
# MATGRAPH_FUZZ_JOBS=N runs N targets at once (the long run: MATGRAPH_FUZZ_JOBS=2 scripts/fuzz.sh 1800).
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-30}
shift || true
dir=${MATGRAPH_FUZZ_DIR:-build-asan}
all=(fuzz_graph_file fuzz_scene fuzz_material_json fuzz_lights fuzz_obj fuzz_image)
targets=("$@")
(( ${#targets[@]} )) || targets=("${all[@]}")

# The same configuration as the sanitizer test run, so that after it (as in CI) nothing is rebuilt.
MATGRAPH_SANITIZE=1 MATGRAPH_BUILD_TARGETS="${targets[*]}" ./scripts/build.sh "$dir" >/dev/null

# Seeds from the repository.
seeds="$dir/seeds"
rm -rf "$seeds"
for t in "${all[@]}"; do mkdir -p "$seeds/$t"; [[ -d tests/fuzz/seeds/$t ]] && cp tests/fuzz/seeds/$t/* "$seeds/$t/"; done
cp samples/graphs/*.json samples/effects/*.json samples/multi_photo/multi_photo.json "$seeds/fuzz_graph_file/"
cp samples/scenes/*.json "$seeds/fuzz_scene/"
cp samples/multi_photo/lights.json "$seeds/fuzz_lights/"
# fuzz_image: the first byte picks the extension (0 png, 1 exr, 2 jpg, 3 tif, 4 hdr, 5 bmp, 6 tga, 7 ppm).
if command -v oiiotool >/dev/null 2>&1; then
  i=0
  for ext in png exr jpg tif hdr bmp tga ppm; do
    tmp="$seeds/small.$ext"
    oiiotool samples/photos/rusty_metal.png --resize 12x9 -o "$tmp" 2>/dev/null && {
      printf "\\x$(printf %02x $i)" | cat - "$tmp" > "$seeds/fuzz_image/rusty_12x9_$ext"; }
    rm -f "$tmp"
    i=$((i + 1))
  done
fi

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:allocator_may_return_null=1}
source scripts/sanitizer-env.sh
summary="$dir/fuzz_summary.csv"
parallel=${MATGRAPH_FUZZ_JOBS:-1}
# Seconds one input may take before it counts as a hang. A long run at `nice 19` beside other work gets a
# sliver of a core at times: give it MATGRAPH_FUZZ_TIMEOUT=120 or so.
unit_timeout=${MATGRAPH_FUZZ_TIMEOUT:-20}

# Runs one target for $secs and writes its summary line to $dir/<target>.result.
run_target() {
  local t=$1 corpus="$dir/corpus/$1" crashes="$dir/crashes/$1" log="$dir/$1.log" rc=0 leaks=1
  mkdir -p "$corpus" "$crashes"
  # fuzz_image runs without leak checks: a corrupt PNG makes libpng longjmp out of OpenImageIO's error
  # handler, past the destructor of the message string it was building (31 bytes inside OIIO 2.4 per bad
  # file; found by this target, see docs/reliability.md). Every other target checks leaks on every input.
  [[ $t == fuzz_image ]] && leaks=0
  ASAN_OPTIONS="$ASAN_OPTIONS:detect_leaks=$leaks" \
  "$dir/bin/$t" -max_total_time="$secs" -timeout="$unit_timeout" -rss_limit_mb=3072 -max_len=65536 -print_final_stats=1 \
    -detect_leaks=$leaks -artifact_prefix="$crashes/" "$corpus" "$seeds/$t" >"$log" 2>&1 || rc=$?
  local execs last cov ft files result=ok rate
  execs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$log" | awk '{print $2}' | tail -1)
  last=$(grep -E '^#[0-9]+' "$log" | tail -1)
  cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$last")
  ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$last")
  files=$(find "$corpus" -type f | wc -l)
  (( rc != 0 )) && result="FAILED (rc $rc, see $log)"
  rate=$(( ${execs:-0} / (secs > 0 ? secs : 1) ))
  echo "$t,$secs,${execs:-0},$rate,${cov:-0},${ft:-0},$files,$result" > "$dir/$t.result"
}

# MATGRAPH_FUZZ_JOBS targets at a time (default one: each target then has a core to itself under CI).
running=0
for t in "${targets[@]}"; do
  rm -f "$dir/$t.result"
  run_target "$t" &
  running=$((running + 1))
  if (( running >= parallel )); then wait -n || true; running=$((running - 1)); fi
done
wait || true

echo "target,seconds,executions,exec_per_s,coverage,features,corpus,result" > "$summary"
failed=0
for t in "${targets[@]}"; do
  line=$(cat "$dir/$t.result" 2>/dev/null || echo "$t,$secs,0,0,0,0,0,FAILED (no result)")
  echo "$line" >> "$summary"
  IFS=, read -r name s execs rate cov ft files result <<<"$line"
  [[ $result == ok ]] || failed=1
  printf '%-20s %4ss  %10s execs  %6s/s  cov %5s  ft %6s  corpus %5s  %s\n' "$name" "$s" "$execs" "$rate" \
    "$cov" "$ft" "$files" "$result"
done
exit $failed
