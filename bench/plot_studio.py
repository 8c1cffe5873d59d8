#!/usr/bin/python3
"""Chart for bench_studio: latency per stage (event, decode, rebuild, render, encode, send) for a map file
saved, a light drag step and a slider step, with the goals.

usage: /usr/bin/python3 bench/plot_studio.py [RESULTS_DIR=bench/results] [CHART_DIR=docs/charts]
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STAGES = ["event", "decode", "rebuild", "render", "encode", "send"]
LABELS = {"file": "map file saved\n(rename into place)", "light": "POST /api/light", "param": "POST /api/param"}
GOALS = {"file": 50, "light": 33, "param": 33}


def main():
    results = sys.argv[1] if len(sys.argv) > 1 else "bench/results"
    charts = sys.argv[2] if len(sys.argv) > 2 else "docs/charts"
    os.makedirs(charts, exist_ok=True)
    with open(os.path.join(results, "studio_latency.csv")) as f:
        rows = list(csv.DictReader(f))
    fig, ax = plt.subplots(figsize=(9, 3.8))
    names = [r["edit"] for r in rows]
    for i, r in enumerate(rows):
        left = 0.0
        for k, s in enumerate(STAGES):
            w = float(r[s + "_ms"])
            ax.barh(i, w, left=left, color=plt.cm.tab10(k), label=s if i == 0 else None)
            left += w
        ax.plot([float(r["median_ms"])], [i], "k|", ms=22, mew=2, label="median total" if i == 0 else None)
        ax.plot([float(r["p95_ms"])], [i], "k|", ms=12, mew=1, alpha=0.5, label="p95 total" if i == 0 else None)
        ax.plot([GOALS[r["edit"]]], [i], "rv", ms=8, label="goal (median)" if i == 0 else None)
    ax.set_yticks(range(len(rows)), [LABELS.get(n, n) for n in names])
    ax.invert_yaxis()
    ax.set_xlabel("milliseconds (mean per stage, stacked: the bar ends at the mean total)")
    ax.set_title("matgraph serve: edit -> new frame received over HTTP (512² object + nine 170² viewports, 256² maps, POM + shadow)",
                 fontsize=9)
    ax.legend(fontsize=8, ncol=3, loc="lower right")
    fig.tight_layout()
    out = os.path.join(charts, "studio_latency.png")
    fig.savefig(out, dpi=110)
    print("wrote", out)


if __name__ == "__main__":
    main()
