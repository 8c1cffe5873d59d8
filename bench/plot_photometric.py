#!/usr/bin/python3
"""Charts for bench_photometric: integration height error against time (by method and size) and photometric
stereo angular error against noise and light count (with and without rejection).
Usage: /usr/bin/python3 bench/plot_photometric.py [CSV_DIR=bench/results] [OUT_DIR=docs/charts]"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

src = sys.argv[1] if len(sys.argv) > 1 else "bench/results"
dst = sys.argv[2] if len(sys.argv) > 2 else "docs/charts"
os.makedirs(dst, exist_ok=True)


def rows(name):
    with open(os.path.join(src, name)) as f:
        return list(csv.DictReader(f))


integ = rows("integrate_error_time.csv")
fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
for ax, surface in zip(axes, ("peaks", "sinusoid")):
    for method, colour in (("dct", "tab:blue"), ("fc", "tab:orange")):
        pts = [r for r in integ if r["method"] == method and r["surface"] == surface]
        t = [float(r["ms"]) for r in pts]
        e = [max(float(r["rmse_texels"]), 1e-12) for r in pts]
        ax.plot(t, e, "o-", color=colour, label=method)
        for r, ti, ei in zip(pts, t, e):
            ax.annotate(r["size"], (ti, ei), textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("height RMSE (texels, mean removed)")
    ax.set_title("%s (labels: image size)" % surface)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
fig.suptitle("Normal integration: error against time")
fig.tight_layout()
fig.savefig(os.path.join(dst, "photometric_integration.png"), dpi=110)

acc = rows("photometric_accuracy.csv")
fig, ax = plt.subplots(figsize=(7.5, 4.8))
counts = sorted({int(r["lights"]) for r in acc})
cmap = plt.get_cmap("viridis")
for i, c in enumerate(counts):
    for rej, style in (("on", "-"), ("off", "--")):
        pts = [r for r in acc if int(r["lights"]) == c and r["rejection"] == rej]
        x = [float(r["noise"]) * 100 for r in pts]
        y = [max(float(r["mean_deg"]), 1e-3) for r in pts]  # noise-free and rejected: exact, drawn at 1e-3
        ax.plot(x, y, style, marker="o", ms=3, color=cmap(i / max(1, len(counts) - 1)),
                label="%d lights, rejection %s" % (c, rej))
ax.set_yscale("log")
ax.set_xlabel("noise (% of full scale, Gaussian sigma; albedo 0.5)")
ax.set_ylabel("mean angular error (degrees; < 1e-3 drawn at 1e-3)")
ax.set_title("Photometric stereo on a sphere cap with attached shadows")
ax.grid(True, which="both", alpha=0.3)
ax.legend(fontsize=7, ncol=2)
fig.tight_layout()
fig.savefig(os.path.join(dst, "photometric_stereo_accuracy.png"), dpi=110)
print("charts in", dst)
