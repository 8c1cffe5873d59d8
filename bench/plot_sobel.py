#!/usr/bin/python3
"""Chart of bench_sobel's CSV: median time per image size for wrap/clamp x default/paper.

Usage: /usr/bin/python3 bench/plot_sobel.py [bench/results/sobel.csv] [docs/charts/sobel.png]
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    src = sys.argv[1] if len(sys.argv) > 1 else "bench/results/sobel.csv"
    dst = sys.argv[2] if len(sys.argv) > 2 else "docs/charts/sobel.png"
    rows = list(csv.DictReader(open(src)))
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for api, style in (("pixels", "-"), ("imagebuf", "--")):
        for border in ("wrap", "clamp"):
            for method in ("default", "paper"):
                pts = sorted((int(r["size"]), float(r["median_ms"])) for r in rows
                             if r["api"] == api and r["border"] == border and r["method"] == method)
                if pts:
                    ax.plot([p[0] for p in pts], [p[1] for p in pts], style, marker="o",
                            label=f"{border}/{method} ({api})")
    ax.axhline(1.0, color="grey", lw=0.8, ls=":")
    ax.text(256, 1.05, "1 ms goal at 256x256", color="grey", fontsize=8)
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("image size (square)")
    ax.set_ylabel("median ms")
    ax.set_title("sobel_normal")
    ax.legend(fontsize=7)
    os.makedirs(os.path.dirname(dst) or ".", exist_ok=True)
    fig.tight_layout()
    fig.savefig(dst, dpi=110)
    print("wrote", dst)


if __name__ == "__main__":
    main()
