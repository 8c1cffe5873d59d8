#!/usr/bin/python3
"""Charts for bench_trace: RMSE against time per sampling strategy, and the meso-geometry modes.

usage: /usr/bin/python3 bench/plot_trace.py [RESULTS_DIR=bench/results] [CHART_DIR=docs/charts]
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


def rows(name):
    with open(os.path.join(results, name)) as f:
        return list(csv.DictReader(f))


strategies = rows("trace_strategies.csv")
labels = {"bsdf": "BSDF sampling only", "light": "light sampling only", "mis": "MIS (power heuristic)",
          "mis_adaptive": "MIS + adaptive sampling"}
fig, ax = plt.subplots(figsize=(6.4, 4.4))
for key, label in labels.items():
    pts = [(float(r["seconds"]), float(r["rel_rmse"])) for r in strategies if r["strategy"] == key]
    if pts:
        ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o-", label=label)
ax.set_xlabel("render time (s, 2 threads)")
ax.set_ylabel("relative RMSE against a 1024-spp MIS reference")
ax.set_title("Painted anisotropic material under an HDR sky")
ax.grid(True, which="both", alpha=0.3)
ax.legend()
fig.tight_layout()
fig.savefig(os.path.join(charts, "trace_strategies.png"), dpi=120)

meso = rows("trace_meso.csv")
fig, ax = plt.subplots(figsize=(6.4, 4.0))
for r in meso:
    t = float(r["build_seconds"]) + float(r["seconds"])
    ax.scatter(t, float(r["rel_rmse_vs_displaced_ref"]), s=60)
    ax.annotate(r["mode"], (t, float(r["rel_rmse_vs_displaced_ref"])), textcoords="offset points", xytext=(6, 4))
ax.set_xlabel("build + render time (s) at equal spp")
ax.set_ylabel("relative RMSE against displaced reference")
ax.set_title("Meso-geometry: normal mapping against true displacement")
ax.grid(True, alpha=0.3)
fig.tight_layout()
fig.savefig(os.path.join(charts, "trace_meso.png"), dpi=120)
print("wrote", os.path.join(charts, "trace_strategies.png"), "and", os.path.join(charts, "trace_meso.png"))
