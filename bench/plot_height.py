#!/usr/bin/python3
"""Chart of bench_height's summary: held-out mean angular error (relative to a flat normal) against the time
of each height_from_photo method on a 1024^2 photo (process CPU ms: on a shared machine wall times count
other processes' turns). Where height_from_photo_times.csv (beside the summary) has the exact-Gaussian
reference's time, an arrow runs from it to the pyramid's.

Usage: /usr/bin/python3 bench/plot_height.py [bench/results/height_from_photo_summary.csv]
                                             [docs/charts/height_from_photo.png]
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    src = sys.argv[1] if len(sys.argv) > 1 else "bench/results/height_from_photo_summary.csv"
    dst = sys.argv[2] if len(sys.argv) > 2 else "docs/charts/height_from_photo.png"
    rows = {r["method"]: r for r in csv.DictReader(open(src))}
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, r in rows.items():
        if name in ("flat", "artist"):
            continue
        ms, ratio = float(r["cpu_ms_1024"]), float(r["heldout_ratio"])
        ax.plot([ms], [ratio], "o", markersize=8)
        ax.annotate(f"{name}\n{ratio:.2f}x", (ms, ratio), textcoords="offset points", xytext=(8, -4), fontsize=8)
    times = os.path.join(os.path.dirname(src), "height_from_photo_times.csv")
    if os.path.exists(times):
        for t in csv.DictReader(open(times)):
            if t["path"] == "exact" and t["method"] in rows:
                ratio = float(rows[t["method"]]["heldout_ratio"])
                ax.annotate("", (float(rows[t["method"]]["cpu_ms_1024"]), ratio), (float(t["cpu_ms_1024"]), ratio),
                            arrowprops={"arrowstyle": "->", "color": "grey", "lw": 0.8})
                ax.plot([float(t["cpu_ms_1024"])], [ratio], "o", mfc="none", color="grey", markersize=7)
                ax.text(float(t["cpu_ms_1024"]), ratio - 0.06 - (0.04 if t["method"] == "bandpass" else 0),
                        t["method"] + " on exact Gaussians", color="grey", fontsize=7, ha="center")
    ax.axhline(1.0, color="grey", lw=0.8, ls=":")
    ax.text(1, 1.01, "flat normal (0,0,1)", color="grey", fontsize=8)
    ax.axhline(0.7, color="tab:red", lw=0.8, ls="--")
    ax.text(1, 0.71, "goal 0.7x", color="tab:red", fontsize=8)
    if "artist" in rows:
        a = float(rows["artist"]["heldout_ratio"])
        ax.axhline(a, color="tab:green", lw=0.8, ls="--")
        ax.text(1, a + 0.01, "the artist's own height map", color="tab:green", fontsize=8)
    ax.axvline(100, color="grey", lw=0.8, ls=":")
    ax.set_xscale("log")
    ax.set_xlim(1, max([3000.0] + [3 * float(r["cpu_ms_1024"]) for r in rows.values()]))
    ax.set_ylim(0, 1.1)
    ax.set_xlabel("process CPU ms for a 1024x1024 photo (median of 7; 2 cores)")
    ax.set_ylabel("mean angular error / flat normal's (held-out sets)")
    ax.set_title("height_from_photo: Sobel-normal error at the best depth vs time")
    os.makedirs(os.path.dirname(dst) or ".", exist_ok=True)
    fig.tight_layout()
    fig.savefig(dst, dpi=110)
    print("wrote", dst)


if __name__ == "__main__":
    main()
