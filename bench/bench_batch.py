"""Benchmarks of matgraph.batch on Dask, measured side by side in one run (docs/scale.md quotes them).

    PYTHONPATH=build/python /usr/bin/python3 bench/bench_batch.py [--items 24] [--size 128]
        [--csv bench/results/bench_batch.csv] [--chart docs/charts/bench_batch.png]

1. Throughput: ``--items`` photos through the default flow + preview: the diffuse maps of the artist-made
   texture sets in ``--textures`` (512 px, taken in turn) when that folder exists, else photos of ``--size`` px
   made here (``--textures ''`` to force them). Each batch a
   fresh ``python3 -m matgraph.batch`` into a fresh output folder, three set-ups alternated
   ``--batch-repeats`` times: one worker process of one matgraph thread, two of one thread (each worker a
   core, as workers are machines in a cluster), and one worker of two threads (what ``--workers 1`` gives on
   a 2-core machine). The goal's figure (>= 1.7 on a 2-core machine) is the ratio of the mean batch times
   (report.json's seconds: cluster start to report) of one and two one-thread workers, with the median of
   the alternated pairs' ratios beside it; the two-thread worker shows what the same cores give when one
   worker takes them all.
2. Dask's own cost per item: 200 empty tasks on the two-worker cluster (submit to result, per task), and, for
   the one-worker batch, wall time minus the items' own seconds, per item.
3. A render (samples/scenes/sphere_sky.json at --render-size px, --render-spp) split in 4 tile tasks over
   2 worker processes (one matgraph thread each, then the merge) against the whole render in one worker of
   2 threads, through the batch's own steps in the workers; the merged image compared bit for bit with the
   CLI's whole render (idiff, zero thresholds).
"""
from __future__ import annotations

import argparse
import csv
import json
import logging
import os
import pathlib
import shutil
import statistics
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


def texture_photos(folder: pathlib.Path, textures: str, n: int) -> bool:
    """The texture sets' diffuse maps, taken in turn, as n photos (symlinks); False when there are none."""
    sets = sorted(pathlib.Path(textures).glob("*/diffuse.png")) if textures else []
    if not sets:
        return False
    folder.mkdir(parents=True, exist_ok=True)
    for i in range(n):
        (folder / f"photo_{i:03d}.png").symlink_to(sets[i % len(sets)].resolve())
    return True


def batch_wall(src: pathlib.Path, out: pathlib.Path, workers: int, threads: int) -> Dict[str, float]:
    """One batch in a fresh `python3 -m matgraph.batch` process (each run starts its own cluster and worker
    server, as a user's does): the batch's own time (report.json: from run() to the report, cluster start
    included) and the process's (interpreter and import too)."""
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "matgraph.batch", str(src), "-o", str(out), "--preview", "--workers",
                        str(workers), "--threads", str(threads), "--no-progress"], capture_output=True, text=True)
    process = time.perf_counter() - t0
    rep = json.loads((out / "report.json").read_text()) if (out / "report.json").exists() else {"ok": False}
    if r.returncode != 0 or not rep["ok"]:
        raise SystemExit(f"batch failed: {r.stderr[-2000:]}")
    if {e["threads"] for e in rep["items"]} != {threads}:
        raise SystemExit(f"batch ran with {sorted({e['threads'] for e in rep['items']})} threads, not {threads}")
    return {"wall": rep["seconds"], "process": process, "item_seconds": sum(e["seconds"] for e in rep["items"])}


def dask_task_overhead_ms(n: int = 200) -> float:
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c, Client(c) as cl:
        cl.submit(abs, 0).result()  # the workers are up
        t0 = time.perf_counter()
        futures = [cl.submit(abs, -i, pure=False) for i in range(n)]
        cl.gather(futures)
        return (time.perf_counter() - t0) / n * 1000.0


def tiles_vs_whole(tmp: pathlib.Path, size: int, spp: int, repeats: int) -> Dict[str, float]:
    """One material rendered in samples/scenes/sphere_sky.json through the batch's own steps (item.finish,
    item.render_tile, in the worker processes): whole on one worker of 2 threads vs 4 tile tasks on 2
    one-thread workers + the merge, both clusters started (matgraph imported) before the clock and set up
    as the batch sets up its own, the two alternated `repeats` times; the medians. Also the whole render
    through the CLI, process start included."""
    import matgraph as mg
    from distributed import Client, LocalCluster
    from matgraph.batch.engine import _fork_workers_from_a_server
    from matgraph.batch.item import Settings, render_tile, finish
    from matgraph.batch.manifest import Item

    photo = tmp / "render_in" / "photo_000.png"
    make_photos(photo.parent, 1, 128)
    out = tmp / "render_out"
    mat = tmp / "source.material"
    g = mg.Graph.load(ROOT / "samples/graphs/single_photo.json")
    g.node("photo")["file"] = str(photo)
    g.node("save")["dir"] = str(mat)
    g.evaluate("save.dir")
    scene = str(ROOT / "samples/scenes/sphere_sky.json")
    sc = tmp / "scene_small.json"
    doc = json.loads(pathlib.Path(scene).read_text())
    doc.setdefault("image", {}).update({"width": size, "height": size})
    for o in doc.get("objects", []):
        if "mesh" in o and not os.path.isabs(o["mesh"]):
            o["mesh"] = str(pathlib.Path(scene).parent / o["mesh"])
    sc.write_text(json.dumps(doc))
    item = Item("r", (str(photo),))
    whole_s = Settings(out=str(tmp / "whole_out"), scene=str(sc), spp=spp, threads=2)
    tiles_s = Settings(out=str(out), scene=str(sc), spp=spp, tiles=4, threads=1)

    def fresh_materials() -> None:  # a new material folder: the workers' scene cache misses, as for a new item
        for d in (whole_s.out, tiles_s.out):
            shutil.rmtree(pathlib.Path(d) / "r.material", ignore_errors=True)
            shutil.copytree(mat, pathlib.Path(d) / "r.material")
    t_whole, t_tiles = [], []
    _fork_workers_from_a_server()  # the batch's own worker start and Dask settings for its local cluster
    kw = dict(threads_per_worker=1, processes=True, dashboard_address=None, preload=["matgraph.batch.item"],
              silence_logs=logging.ERROR)
    with LocalCluster(n_workers=1, **kw) as c1, Client(c1) as one, LocalCluster(n_workers=2, **kw) as c2, \
            Client(c2) as two:
        for _ in range(repeats):
            fresh_materials()
            t0 = time.perf_counter()
            one.submit(finish, whole_s, item, "bench", pure=False).result()
            t_whole.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            parts = [two.submit(render_tile, tiles_s, item, k, pure=False) for k in range(4)]
            two.submit(finish, tiles_s, item, "bench", *parts, pure=False).result()
            t_tiles.append(time.perf_counter() - t0)
    cli = cli_path()
    t0 = time.perf_counter()
    subprocess.run([cli, "render", str(sc), "--material", str(mat), "-o", str(tmp / "cli.exr"), "--spp", str(spp),
                    "--threads", "2", "--quiet"], check=True)
    t_cli = time.perf_counter() - t0
    same = all(subprocess.run(["idiff", "-fail", "0", "-warn", "0", str(tmp / "cli.exr"), str(f)],
                              capture_output=True).returncode == 0
               for f in (out / "r.exr", pathlib.Path(whole_s.out) / "r.exr"))
    return {"whole": statistics.median(t_whole), "tiles": statistics.median(t_tiles), "cli_whole": t_cli,
            "identical": float(same), "ratios": [t / w for t, w in zip(t_tiles, t_whole)]}


def cli_path():
    from matgraph.__main__ import cli_path as find
    return find()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--items", type=int, default=24)
    ap.add_argument("--size", type=int, default=512, help="size of the photos made here (without --textures)")
    ap.add_argument("--textures", default="/work/shared/textures",
                    help="folder of texture sets whose diffuse.png are the photos ('' : make photos)")
    ap.add_argument("--batch-repeats", type=int, default=3, help="the three set-ups' batches, alternated")
    ap.add_argument("--render-size", type=int, default=320, help="render width and height (pixels)")
    ap.add_argument("--render-spp", type=int, default=64)
    ap.add_argument("--render-repeats", type=int, default=3, help="whole and tiled renders, alternated")
    ap.add_argument("--csv", default=str(ROOT / "bench/results/bench_batch.csv"))
    ap.add_argument("--chart", default=str(ROOT / "docs/charts/bench_batch.png"))
    args = ap.parse_args()
    assert cli_path(), "no matgraph CLI"
    load0 = os.getloadavg()[0]
    rows: List[Dict[str, object]] = []
    with tempfile.TemporaryDirectory(prefix="bench_batch-") as d:
        tmp = pathlib.Path(d)
        real = texture_photos(tmp / "in", args.textures, args.items)
        if not real:
            make_photos(tmp / "in", args.items, args.size)
        setups = {"1x1": (1, 1), "2x1": (2, 1), "1x2": (1, 2)}  # workers x matgraph threads per worker
        runs: Dict[str, List[Dict[str, float]]] = {k: [] for k in setups}
        for rep in range(args.batch_repeats):  # alternated, so a change of the machine's load hits all three
            for k, (w, t) in setups.items():
                runs[k].append(batch_wall(tmp / "in", tmp / f"out{k}_{rep}", w, t))
        mean = {k: {m: sum(r[m] for r in v) / len(v) for m in v[0]} for k, v in runs.items()}
        one, two, one_wide = mean["1x1"], mean["2x1"], mean["1x2"]
        overhead = dask_task_overhead_ms()
        per_item_gap = (one["wall"] - one["item_seconds"]) / args.items * 1000.0
        render = tiles_vs_whole(tmp, args.render_size, args.render_spp, args.render_repeats)
    speedup = one["wall"] / two["wall"]
    rows += [
        {"metric": "batch_wall_1_worker_1_thread_s", "value": round(one["wall"], 3)},
        {"metric": "batch_wall_2_workers_1_thread_s", "value": round(two["wall"], 3)},
        {"metric": "batch_wall_1_worker_2_threads_s", "value": round(one_wide["wall"], 3)},
        {"metric": "speedup_2_vs_1", "value": round(speedup, 3)},
        {"metric": "speedup_2_vs_1_per_run", "value": " ".join(f"{a['wall'] / b['wall']:.3f}"
                                                                for a, b in zip(runs["1x1"], runs["2x1"]))},
        {"metric": "speedup_2_vs_1_median_of_runs",
         "value": round(statistics.median(a["wall"] / b["wall"] for a, b in zip(runs["1x1"], runs["2x1"])), 3)},
        {"metric": "speedup_2_workers_vs_1_worker_of_2_threads", "value": round(one_wide["wall"] / two["wall"], 3)},
        {"metric": "speedup_1_worker_2_threads_vs_1_thread", "value": round(one["wall"] / one_wide["wall"], 3)},
        {"metric": "batch_process_1_worker_s", "value": round(one["process"], 3)},
        {"metric": "batch_process_2_workers_s", "value": round(two["process"], 3)},
        {"metric": "item_seconds_mean_1_thread_s", "value": round(one["item_seconds"] / args.items, 4)},
        {"metric": "item_seconds_mean_2_threads_s", "value": round(one_wide["item_seconds"] / args.items, 4)},
        {"metric": "item_seconds_mean_2_workers_s", "value": round(two["item_seconds"] / args.items, 4)},
        {"metric": "dask_empty_task_ms", "value": round(overhead, 3)},
        {"metric": "batch_overhead_per_item_ms", "value": round(per_item_gap, 2)},
        {"metric": "render_whole_cli_2_threads_s", "value": round(render["cli_whole"], 3)},
        {"metric": "render_whole_2_threads_s", "value": round(render["whole"], 3)},
        {"metric": "render_4_tiles_2_workers_s", "value": round(render["tiles"], 3)},
        {"metric": "tiles_vs_whole_ratio", "value": round(render["tiles"] / render["whole"], 3)},
        {"metric": "tiles_vs_whole_ratio_max", "value": round(max(render["ratios"]), 3)},
        {"metric": "merged_bit_identical", "value": int(render["identical"])},
        {"metric": "load_average_start", "value": round(load0, 2)},
        {"metric": "load_average_end", "value": round(os.getloadavg()[0], 2)},
    ]
    photos = "the texture sets' diffuse maps" if real else f"made here, {args.size} px"
    rows.append({"metric": "photos", "value": photos})
    os.makedirs(os.path.dirname(args.csv), exist_ok=True)
    with open(args.csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["metric", "value"])
        w.writeheader()
        w.writerows(rows)
    for r in rows:
        print(f"{r['metric']:32s} {r['value']}")
    print(f"items={args.items} photos: {photos}; render={args.render_size}px/{args.render_spp}spp "
          f"cores={os.cpu_count()} load={os.getloadavg()[0]:.1f}")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(1, 2, figsize=(8, 3.2))
        ax[0].bar(["1 worker\n1 thread", "2 workers\n1 thread each", "1 worker\n2 threads"],
                  [one["wall"], two["wall"], one_wide["wall"]], color=["#888", "#2a7", "#aaa"])
        ax[0].set_ylabel("seconds")
        ax[0].set_title(f"{args.items} items, flow + preview ({speedup:.2f}x)")
        ax[1].bar(["whole, 1 worker\nof 2 threads", "4 tiles + merge,\n2 workers"], [render["whole"], render["tiles"]],
                  color=["#888", "#27a"])
        ax[1].set_ylabel("seconds")
        ax[1].set_title(f"render: tiles vs whole ({render['tiles'] / render['whole']:.2f}x"
                        + (", bit-identical)" if render["identical"] else ")"))
        fig.tight_layout()
        os.makedirs(os.path.dirname(args.chart), exist_ok=True)
        fig.savefig(args.chart, dpi=110)
    except ImportError:
        print("matplotlib missing: no chart", file=sys.stderr)
    return 0 if render["identical"] else 1


if __name__ == "__main__":
    sys.exit(main())
