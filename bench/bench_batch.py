"""Benchmarks of matgraph.batch on Dask, measured side by side in one run (docs/scale.md quotes them).

    PYTHONPATH=build/python /usr/bin/python3 bench/bench_batch.py [--items 24] [--size 128]
        [--csv bench/results/bench_batch.csv] [--chart docs/charts/bench_batch.png]

1. Throughput: ``--items`` photos (``--size`` px, made here) through the default flow + preview, once with one
   local worker process and once with two, each into a fresh output folder; the figure is the ratio of the
   wall times (goal on a 2-core machine: >= 1.7).
2. Dask's own cost per item: 200 empty tasks on the two-worker cluster (submit to result, per task), and, for
   the one-worker batch, wall time minus the items' own seconds, per item.
3. A render (samples/scenes/sphere_sky.json at --render-size px, --render-spp) split in 4 bands of rows over
   2 workers (one matgraph thread each, then `matgraph merge`) against the whole render on the same 2
   threads; the merged image compared bit for bit (idiff, zero thresholds).
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import pathlib
import struct
import subprocess
import sys
import tempfile
import time
import zlib
from typing import Dict, List

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]


def write_png(path: pathlib.Path, rgb: np.ndarray) -> None:
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[y].tobytes() for y in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) +
                     chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def make_photos(folder: pathlib.Path, n: int, size: int) -> None:
    """Photos with structure (blurred noise plus stripes), so the flow's segmentation and height have work."""
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(1)
    y, x = np.mgrid[0:size, 0:size] / size
    for i in range(n):
        noise = rng.random((size, size))
        for _ in range(3):
            noise = (noise + np.roll(noise, 1, 0) + np.roll(noise, 1, 1) + np.roll(noise, -1, 0)) / 4
        base = 0.5 + 0.3 * np.sin(2 * np.pi * (x * (2 + i % 5) + y)) * noise
        rgb = np.stack([base, base * 0.8, base * 0.6], -1)
        write_png(folder / f"photo_{i:03d}.png", (np.clip(rgb, 0, 1) * 255).astype(np.uint8))


def batch_wall(src: pathlib.Path, out: pathlib.Path, workers: int) -> Dict[str, float]:
    from matgraph import batch
    t0 = time.perf_counter()
    rep = batch.run(str(src), str(out), preview=True, workers=workers, progress=False)
    wall = time.perf_counter() - t0
    if not rep["ok"]:
        raise SystemExit(f"batch failed: {json.dumps(rep['items'][:3])}")
    return {"wall": wall, "item_seconds": sum(e["seconds"] for e in rep["items"])}


def dask_task_overhead_ms(n: int = 200) -> float:
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c, Client(c) as cl:
        cl.submit(abs, 0).result()  # the workers are up
        t0 = time.perf_counter()
        futures = [cl.submit(abs, -i, pure=False) for i in range(n)]
        cl.gather(futures)
        return (time.perf_counter() - t0) / n * 1000.0


def tiles_vs_whole(tmp: pathlib.Path, cli: str, size: int, spp: int) -> Dict[str, float]:
    """One material rendered in samples/scenes/sphere_sky.json: whole on 2 threads vs 4 tiles on 2 workers."""
    from distributed import Client, LocalCluster
    from matgraph.batch.item import Settings, render_tile, finish
    from matgraph.batch.manifest import Item

    photo = tmp / "render_in" / "photo_000.png"
    make_photos(photo.parent, 1, 128)
    mat = tmp / "render_out" / "r.material"
    subprocess.run([cli, "create", str(photo), "-o", str(mat), "--quiet"], check=True)
    scene = str(ROOT / "samples/scenes/sphere_sky.json")
    sc = tmp / "scene_small.json"
    doc = json.loads(pathlib.Path(scene).read_text())
    doc.setdefault("image", {}).update({"width": size, "height": size})
    for o in doc.get("objects", []):
        if "mesh" in o and not os.path.isabs(o["mesh"]):
            o["mesh"] = str(pathlib.Path(scene).parent / o["mesh"])
    sc.write_text(json.dumps(doc))
    whole = tmp / "whole.exr"
    t0 = time.perf_counter()
    subprocess.run([cli, "render", str(sc), "--material", str(mat), "-o", str(whole), "--spp", str(spp), "--threads",
                    "2", "--quiet"], check=True)
    t_whole = time.perf_counter() - t0
    # The tiles through the batch's own steps (item.render_tile, item.finish) on two one-thread workers.
    s = Settings(out=str(tmp / "render_out"), cli=cli, scene=str(sc), spp=spp, tiles=4, threads=1)
    item = Item("r", (str(photo),))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c, Client(c) as cl:
        cl.submit(abs, 0).result()
        t0 = time.perf_counter()
        parts = [cl.submit(render_tile, s, item, k, pure=False) for k in range(4)]
        cl.submit(finish, s, item, "bench", *parts, pure=False).result()
        t_tiles = time.perf_counter() - t0
    same = subprocess.run(["idiff", "-fail", "0", "-warn", "0", str(whole), str(tmp / "render_out" / "r.exr")],
                          capture_output=True).returncode == 0
    return {"whole": t_whole, "tiles": t_tiles, "identical": float(same)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--items", type=int, default=24)
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--render-size", type=int, default=320, help="render width and height (pixels)")
    ap.add_argument("--render-spp", type=int, default=64)
    ap.add_argument("--csv", default=str(ROOT / "bench/results/bench_batch.csv"))
    ap.add_argument("--chart", default=str(ROOT / "docs/charts/bench_batch.png"))
    args = ap.parse_args()
    from matgraph.__main__ import cli_path
    cli = cli_path()
    assert cli, "no matgraph CLI"
    rows: List[Dict[str, object]] = []
    with tempfile.TemporaryDirectory(prefix="bench_batch-") as d:
        tmp = pathlib.Path(d)
        make_photos(tmp / "in", args.items, args.size)
        one = batch_wall(tmp / "in", tmp / "out1", 1)
        two = batch_wall(tmp / "in", tmp / "out2", 2)
        overhead = dask_task_overhead_ms()
        per_item_gap = (one["wall"] - one["item_seconds"]) / args.items * 1000.0
        render = tiles_vs_whole(tmp, cli, args.render_size, args.render_spp)
    speedup = one["wall"] / two["wall"]
    rows += [
        {"metric": "batch_wall_1_worker_s", "value": round(one["wall"], 3)},
        {"metric": "batch_wall_2_workers_s", "value": round(two["wall"], 3)},
        {"metric": "speedup_2_vs_1", "value": round(speedup, 3)},
        {"metric": "item_seconds_mean_s", "value": round(one["item_seconds"] / args.items, 4)},
        {"metric": "dask_empty_task_ms", "value": round(overhead, 3)},
        {"metric": "batch_overhead_per_item_ms", "value": round(per_item_gap, 2)},
        {"metric": "render_whole_2_threads_s", "value": round(render["whole"], 3)},
        {"metric": "render_4_tiles_2_workers_s", "value": round(render["tiles"], 3)},
        {"metric": "tiles_vs_whole_ratio", "value": round(render["tiles"] / render["whole"], 3)},
        {"metric": "merged_bit_identical", "value": int(render["identical"])},
    ]
    os.makedirs(os.path.dirname(args.csv), exist_ok=True)
    with open(args.csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["metric", "value"])
        w.writeheader()
        w.writerows(rows)
    for r in rows:
        print(f"{r['metric']:32s} {r['value']}")
    print(f"items={args.items} size={args.size} render={args.render_size}px/{args.render_spp}spp "
          f"cores={os.cpu_count()} load={os.getloadavg()[0]:.1f}")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(1, 2, figsize=(8, 3.2))
        ax[0].bar(["1 worker", "2 workers"], [one["wall"], two["wall"]], color=["#888", "#2a7"])
        ax[0].set_ylabel("seconds")
        ax[0].set_title(f"{args.items} items, flow + preview ({speedup:.2f}x)")
        ax[1].bar(["whole, 2 threads", "4 tiles, 2 workers"], [render["whole"], render["tiles"]], color=["#888", "#27a"])
        ax[1].set_title("render: tiles vs whole" + (" (bit-identical)" if render["identical"] else ""))
        fig.tight_layout()
        os.makedirs(os.path.dirname(args.chart), exist_ok=True)
        fig.savefig(args.chart, dpi=110)
    except ImportError:
        print("matplotlib missing: no chart", file=sys.stderr)
    return 0 if render["identical"] else 1


if __name__ == "__main__":
    sys.exit(main())
