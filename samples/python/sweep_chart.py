"""Sweep one parameter and chart error against time with matplotlib.

    /usr/bin/python3 samples/python/sweep_chart.py OUT_DIR [--photo PHOTO] [--size N] [--values 256,1024,...]

The k-means of segmentation_to_index runs on `max_samples` pixels: fewer is faster but classifies less
reliably. Each value is evaluated on the same photo; the error is the mean absolute difference of the index
map from the one computed with the most samples, the time is the node's kernel time from the graph's report.
Writes sweep.csv and sweep.png (error against milliseconds, one point per value).
"""
from __future__ import annotations

import argparse
import csv
import pathlib
import sys
from typing import List, Optional, Tuple

import numpy as np

import matgraph as mg

HERE = pathlib.Path(__file__).resolve().parent
PHOTO = HERE.parent / "photos" / "rusty_metal.png"


def sweep(photo: pathlib.Path, size: int, values: List[int], repeats: int) -> List[Tuple[int, float, float]]:
    """(value, seconds, error) for every value; the largest value is the reference."""
    g = mg.Graph()
    src = g.add("load_image", "photo", file=str(photo.resolve()))
    small = g.add("resize", "small", image=src.image, width=size, height=size)
    seg = g.add("segmentation_to_index", "index", diffuse=small.image, k=3, mode="feathered", feather=8.0)
    reference = None
    rows = []
    for v in sorted(values, reverse=True):
        seg["max_samples"] = v
        best = float("inf")
        index = None
        for r in range(repeats):
            seg["seed"] = r + 1
            index = g.evaluate([seg.index])["index.index"]
            best = min(best, next(n["seconds"] for n in g.report["nodes"] if n["id"] == "index"))
        assert index is not None
        if reference is None:
            reference = index
        rows.append((v, best, float(np.abs(index - reference).mean())))
    return sorted(rows)


def chart(rows: List[Tuple[int, float, float]], file: pathlib.Path) -> None:
    """Error against milliseconds, each point labelled with its value."""
    import matplotlib  # type: ignore[import]
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # type: ignore[import]
    fig, ax = plt.subplots(figsize=(6, 4))
    ms = [r[1] * 1e3 for r in rows]
    err = [r[2] for r in rows]
    ax.plot(ms, err, "o-")
    for (v, _, _), x, y in zip(rows, ms, err):
        ax.annotate(str(v), (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set_xlabel("segmentation_to_index time (ms)")
    ax.set_ylabel("mean |index - reference|")
    ax.set_title("k-means samples: error against time")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(file, dpi=100)
    plt.close(fig)


def main(argv: Optional[List[str]] = None) -> int:
    """Command-line entry point; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out", type=pathlib.Path)
    ap.add_argument("--photo", type=pathlib.Path, default=PHOTO)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--values", default="256,1024,4096,16384,65536")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    try:
        rows = sweep(a.photo, a.size, [int(v) for v in a.values.split(",")], a.repeats)
    except mg.Error as e:
        print(f"sweep_chart: {e}", file=sys.stderr)
        return 1
    with open(a.out / "sweep.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["max_samples", "seconds", "error"])
        w.writerows(rows)
    chart(rows, a.out / "sweep.png")
    for value, seconds, error in rows:
        print(f"max_samples {value:>8}: {seconds * 1e3:8.2f} ms, error {error:.5f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
