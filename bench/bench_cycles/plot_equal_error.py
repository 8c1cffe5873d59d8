#!/usr/bin/python3
"""Chart for bench_trace --scenes: relative RMSE against sampling time, matgraph and Cycles, one panel per
benchmark scene, with Cycles' 64-spp error marked (the equal-error comparison).

usage: /usr/bin/python3 bench/bench_cycles/plot_equal_error.py [RESULTS_DIR=bench/results] [CHART_DIR=docs/charts]
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

results = sys.argv[1] if len(sys.argv) > 1 else "bench/results"
charts = sys.argv[2] if len(sys.argv) > 2 else "docs/charts"
os.makedirs(charts, exist_ok=True)

with open(os.path.join(results, "trace_equal_error.csv")) as f:
    curves = list(csv.DictReader(f))
with open(os.path.join(results, "trace_scenes.csv")) as f:
    summary = {r["scene"]: r for r in csv.DictReader(f)}

scenes = list(dict.fromkeys(r["scene"] for r in curves))
fig, axes = plt.subplots(1, len(scenes), figsize=(5.2 * len(scenes), 4.2), squeeze=False)
for ax, scene in zip(axes[0], scenes):
    # One colour per renderer in every panel; the geometric light choice is drawn only where a scene has
    # several lights (bench_trace renders it as the BSDF-aware choice's baseline). Adaptive points are
    # labelled with the uniform spp whose error they aimed near, not their own mean spp.
    for renderer, style, colour, label in (
        ("matgraph", "o-", "tab:blue", "matgraph"),
        ("matgraph_geometric_choice", "^:", "tab:green", "matgraph, light choice by geometry alone"),
        ("matgraph_adaptive", "d-.", "tab:purple", "matgraph, adaptive sampling"),
        ("cycles", "s--", "tab:orange", "cycles"),
    ):
        pts = [r for r in curves if r["scene"] == scene and r["renderer"] == renderer]
        if not pts:
            continue
        t = [float(r["seconds"]) for r in pts]
        e = [float(r["rel_rmse"]) for r in pts]
        ax.loglog(t, e, style, color=colour, label=label)
        for r, x, y in zip(pts, t, e):
            ax.annotate(r["spp"], (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
    s = summary.get(scene)
    if s and float(s["cycles_err64"]) > 0:
        ax.axhline(float(s["cycles_err64"]), color="grey", lw=0.8, ls=":")
        ax.set_title("%s: equal error at %.2fx Cycles' time" % (scene, float(s["time_ratio"])))
    else:
        ax.set_title(scene)
    ax.set_xlabel("sampling time (s, 2 threads)")
    ax.set_ylabel("rel RMSE vs both references")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
fig.tight_layout()
fig.savefig(os.path.join(charts, "trace_equal_error.png"), dpi=110)
print("wrote", os.path.join(charts, "trace_equal_error.png"))
