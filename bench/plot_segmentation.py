#!/usr/bin/python3
"""Charts for bench_segmentation: k-means time against K, and label error against time for several
max_samples. Usage: plot_segmentation.py [CSV] [OUT_DIR] (defaults: bench/results/segmentation.csv, docs/charts)."""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
src = sys.argv[1] if len(sys.argv) > 1 else os.path.join(root, "bench", "results", "segmentation.csv")
out = sys.argv[2] if len(sys.argv) > 2 else os.path.join(root, "docs", "charts")
os.makedirs(out, exist_ok=True)
rows = list(csv.DictReader(open(src)))

fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.5))
by_k = [r for r in rows if r["series"] == "by_k"]
ks = [int(r["k"]) for r in by_k]
a.plot(ks, [float(r["wall_ms"]) for r in by_k], "o-", label="wall")
a.plot(ks, [float(r["cpu_ms"]) for r in by_k], "s--", label="CPU (all threads)")
a.set_xlabel("K (classes)")
a.set_ylabel("ms at 1024x1024")
a.set_title("segmentation_to_index, max_samples 65536 (photo)")
a.axhline(150, color="grey", lw=0.8, ls=":", label="goal 150 ms")
a.legend()
a.grid(alpha=0.3)

series = {}
for r in rows:
    if r["series"] == "samples":
        series.setdefault((r["image"], int(r["k"])), []).append(r)
for (image, k), rs in sorted(series.items()):
    t = [float(r["cpu_ms"]) for r in rs]
    e = [max(float(r["error"]), 1e-4) for r in rs]
    b.plot(t, e, "o-", label=f"{image}, K={k}")
    for r, x, y in zip(rs, t, e):
        n = int(r["max_samples"])
        b.annotate(f"{n // 1024}k" if n < 1 << 20 else "all", (x, y), textcoords="offset points", xytext=(4, 4),
                   fontsize=7)
b.set_xscale("log")
b.set_yscale("log")
b.set_xlabel("CPU time, ms, all threads (log); wall time is in the CSV")
b.set_ylabel("pixels labelled unlike the all-pixel run\n(fraction, best class matching; 0 drawn at 1e-4)")
b.set_title("error against time; labels: max_samples")
b.legend()
b.grid(alpha=0.3, which="both")
fig.tight_layout()
path = os.path.join(out, "segmentation.png")
fig.savefig(path, dpi=110)
print("wrote", path)
