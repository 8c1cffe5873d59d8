#!/usr/bin/python3
"""Charts for bench_trace: RMSE against time per sampling strategy, the meso-geometry modes, matgraph against
Cycles on the matched scene, and the isolating variants (bench_trace --isolate) when their CSV is there.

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
wrote = [os.path.join(charts, "trace_strategies.png"), os.path.join(charts, "trace_meso.png")]

cyc = {r["renderer"]: r for r in rows("trace_cycles.csv")}
if "cycles" in cyc:
    fig, axes = plt.subplots(1, 2, figsize=(8.0, 3.6))
    names = ["matgraph", "cycles"]
    pps = [float(cyc[n]["paths_per_s"]) / 1e6 for n in names]
    err = [float(cyc[n].get("rel_rmse_vs_both_refs") or cyc[n]["rel_rmse_vs_own_ref"]) for n in names]
    axes[0].bar(names, pps, color=["tab:blue", "tab:orange"])
    axes[0].set_ylabel("million paths per second (2 threads)")
    axes[1].bar(names, err, color=["tab:blue", "tab:orange"])
    axes[1].set_ylabel("relative RMSE at %s spp" % cyc["matgraph"]["spp"])
    fig.suptitle("Matched scene: matgraph against Cycles (Blender 3.4)")
    fig.tight_layout()
    fig.savefig(os.path.join(charts, "trace_cycles.png"), dpi=120)
    wrote.append(os.path.join(charts, "trace_cycles.png"))

if os.path.exists(os.path.join(results, "trace_isolate.csv")):
    iso = rows("trace_isolate.csv")
    fig, ax = plt.subplots(figsize=(7.2, 3.8))
    ax.barh([r["variant"] for r in iso], [float(r["matgraph_over_cycles"]) - 1.0 for r in iso], color="tab:blue")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("mean matgraph / mean Cycles - 1")
    ax.set_title("Isolating variants, %s spp each" % iso[0]["spp"])
    ax.grid(True, axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(charts, "trace_isolate.png"), dpi=120)
    wrote.append(os.path.join(charts, "trace_isolate.png"))
print("wrote", ", ".join(wrote))
