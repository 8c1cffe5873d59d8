#!/bin/bash
# Compares bench_flow of two builds in one run, alternating them so that the machine's drift (a shared,
# noisy 2-core box) falls on both alike. Usage:
#   bench/compare_flow.sh BASE_BENCH_FLOW [ROUNDS] [BASE_FLAT_GRAPH]
# BASE_BENCH_FLOW is the bench_flow binary of the revision to compare against (e.g. a worktree of the
# previous release); this tree's is build/bin/bench_flow. Each round runs: the base on its own default flow,
# this tree on the same flat graph file (BASE_FLAT_GRAPH, default: the base tree's samples/graphs/single_photo.json),
# this tree on its sub-graph flow. Prints the median of the rounds' medians and the ratios to the base;
# writes bench/results/compare_flow.csv.
set -euo pipefail
cd "$(dirname "$0")/.."
base=${1:?usage: bench/compare_flow.sh BASE_BENCH_FLOW [ROUNDS] [BASE_FLAT_GRAPH]}
rounds=${2:-5}
flat=${3:-$(cd "$(dirname "$base")/../.." && pwd)/samples/graphs/single_photo.json}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for ((r = 0; r < rounds; ++r)); do
    for which in base flat sub; do
        mkdir -p "$out/$which"
        case $which in
            base) "$base" "$PWD/samples/photos/rusty_metal.png" "$out/$which" >/dev/null 2>&1 ;;
            flat) MATGRAPH_BENCH_FLOW_GRAPH=$flat build/bin/bench_flow "$PWD/samples/photos/rusty_metal.png" "$out/$which" >/dev/null 2>&1 ;;
            sub) build/bin/bench_flow "$PWD/samples/photos/rusty_metal.png" "$out/$which" >/dev/null 2>&1 ;;
        esac
        awk -F, -v w=$which -v r=$r 'NR > 1 && ($1 == "whole_flow_1024_cold" || $1 == "reeval_mask_fresnel_1024") {print w "," r "," $1 "," $2}' \
            "$out/$which/bench_flow.csv" >> "$out/all.csv"
    done
done
/usr/bin/python3 - "$out/all.csv" bench/results/compare_flow.csv <<'PY'
import csv, statistics, sys
rows = list(csv.reader(open(sys.argv[1])))
med = {}
for which, _, measure, ms in rows:
    med.setdefault((which, measure), []).append(float(ms))
with open(sys.argv[2], "w") as f:
    f.write("build,measure,median_ms,ratio_to_base,rounds\n")
    for measure in ("whole_flow_1024_cold", "reeval_mask_fresnel_1024"):
        base = statistics.median(med[("base", measure)])
        for which, name in (("base", "base (its flat flow)"), ("flat", "this tree, same flat flow"), ("sub", "this tree, sub-graph flow")):
            m = statistics.median(med[(which, measure)])
            print(f"{measure:26s} {name:28s} {m:9.2f} ms  x{m / base:.3f}")
            f.write(f"{which},{measure},{m:.3f},{m / base:.4f},{len(med[(which, measure)])}\n")
PY
echo "wrote bench/results/compare_flow.csv"
