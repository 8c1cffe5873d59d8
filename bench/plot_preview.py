#!/usr/bin/python3
"""Chart for bench_preview: POM layer count against error (vs 256 layers) and against render time.

usage: /usr/bin/python3 bench/plot_preview.py [RESULTS_DIR=bench/results] [CHART_DIR=docs/charts]
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    results = sys.argv[1] if len(sys.argv) > 1 else "bench/results"
    charts = sys.argv[2] if len(sys.argv) > 2 else "docs/charts"
    os.makedirs(charts, exist_ok=True)
    with open(os.path.join(results, "preview_pom_layers.csv")) as f:
        rows = list(csv.DictReader(f))
    fixed = [r for r in rows if r["layers"] != "adaptive"]
    adaptive = [r for r in rows if r["layers"] == "adaptive"]
    layers = [int(r["layers"]) for r in fixed]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    for key, label in (("rms_object", "object 512x512"), ("rms_sheet", "design sheet")):
        ax1.loglog(layers, [max(float(r[key]), 1e-7) for r in fixed], "o-", label=label)
        if adaptive:
            ax1.axhline(max(float(adaptive[0][key]), 1e-7), ls="--", lw=0.8,
                        color=ax1.lines[-1].get_color(), label=label + ", adaptive 8..32")
    ax1.set_xscale("log", base=2)
    ax1.set_xlabel("POM layers (fixed)")
    ax1.set_ylabel("RMS error vs 256 layers (linear RGB)")
    ax1.set_title("Error against layer count")
    ax1.legend(fontsize=8)
    ax1.grid(True, which="both", alpha=0.3)
    ms = [float(r["render_ms"]) for r in fixed]
    ax2.semilogx(layers, ms, "o-", label="fixed layers")
    if adaptive:
        ax2.axhline(float(adaptive[0]["render_ms"]), ls="--", color="gray", label="adaptive 8..32")
    ax2.set_xscale("log", base=2)
    ax2.set_xlabel("POM layers (fixed)")
    ax2.set_ylabel("render time per frame, ms (sheet + object)")
    ax2.set_title("Frame time against layer count")
    ax2.legend(fontsize=8)
    ax2.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    out = os.path.join(charts, "preview_pom_layers.png")
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == "__main__":
    main()
