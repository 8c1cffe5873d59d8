"""Benchmarks of the Python package, measured side by side in one run (docs/python.md quotes them).

    PYTHONPATH=build/python /usr/bin/python3 bench/bench_python.py [--reps N] [--csv bench/results/python.csv]

1. The default creation flow (samples/graphs/single_photo.json on the bundled photo): Graph.evaluate from
   Python against `matgraph run --report` (the same graph through the CLI's evaluator), both cold (a fresh
   graph, so nothing is cached) and alternated rep by rep; the figure is the ratio of the medians of the
   evaluation times each reports (goal: within 5%), with process wall times beside it.
2. The per-call overhead of a trivial Python node: a chain of 64 nodes that return their input, against a
   chain of 64 C++ `levels` nodes on the same 1x1 image, rerun whole by a parameter change on the first; per
   node, the kernel time the evaluator reports (GIL, conversions and the call) and the wall time.
3. run_node on a 1024^2 RGB image: float32 (read in place) against float64 (converted first) and against a
   numpy copy of the array, to show that a float32 input costs no copy.
"""
from __future__ import annotations

import argparse
import csv
import os
import pathlib
import re
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any, Callable, Dict, List

import numpy as np

import matgraph as mg
from matgraph.__main__ import cli_path

REPO = pathlib.Path(__file__).resolve().parents[1]
FLOW = REPO / "samples" / "graphs" / "single_photo.json"


def median_time(fn: Callable[[], Any], reps: int) -> float:
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def default_flow(reps: int, out: str) -> Dict[str, float]:
    cli = cli_path()
    assert cli, "matgraph binary not found"
    py_eval, py_wall, cli_eval, cli_wall = [], [], [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        r = subprocess.run([cli, "run", str(FLOW), "--set", f"save.dir={out}/cli.material", "--report"],
                           capture_output=True, text=True, check=True)
        cli_wall.append(time.perf_counter() - t0)
        m = re.search(r"([0-9.]+)\s*ms total|total[^0-9]*([0-9.]+)\s*(ms|s)\b", r.stdout + r.stderr)
        if m is None:
            raise SystemExit("cannot read the evaluation time from `matgraph run --report`:\n" + r.stdout + r.stderr)
        if m.group(1):
            cli_eval.append(float(m.group(1)) / 1e3)
        else:
            cli_eval.append(float(m.group(2)) / (1e3 if m.group(3) == "ms" else 1.0))
        t0 = time.perf_counter()
        g = mg.Graph.load(FLOW)
        g["save"]["dir"] = f"{out}/py.material"
        t1 = time.perf_counter()
        g.evaluate()
        t2 = time.perf_counter()
        py_eval.append(t2 - t1)
        py_wall.append(t2 - t0)
    res = {"cli_eval_s": statistics.median(cli_eval), "py_eval_s": statistics.median(py_eval),
           "cli_wall_s": statistics.median(cli_wall), "py_wall_s": statistics.median(py_wall)}
    res["ratio"] = res["py_eval_s"] / res["cli_eval_s"]
    return res


@mg.node("bench_py_identity", inputs={"image": "image"}, params={"k": (0, 0, 1 << 30, "changes to rerun")},
         outputs={"image": "image"})
def _identity(image: Any, k: int) -> Any:
    return image


def node_overhead(reps: int, chain: int = 64) -> Dict[str, float]:
    def build(kind: str) -> Callable[[], Any]:
        g = mg.Graph()
        prev = g.add_array("src", np.full((1, 1, 1), 0.5, np.float32)).image
        first = None
        for i in range(chain):
            n = g.add("bench_py_identity", f"n{i}", image=prev) if kind == "py" else \
                g.add("levels", f"n{i}", image=prev)
            first = first or n
            prev = n.image
        counter = [0]

        def run() -> float:
            counter[0] += 1  # a new value on the first node reruns the whole chain
            if kind == "py":
                first["k"] = counter[0]
            else:
                first["gamma"] = 1.0 + (counter[0] % 1000) * 1e-4
            t0 = time.perf_counter()
            g.evaluate([prev], threads=1)
            wall = time.perf_counter() - t0
            kernels.append(sum(n["seconds"] for n in g.report["nodes"] if n["id"] != "src") / chain)
            return wall
        kernels: List[float] = []
        run()
        walls = [run() for _ in range(reps)]
        return lambda: (statistics.median(walls) / chain, statistics.median(kernels))
    py_wall, py_kernel = build("py")()
    cpp_wall, cpp_kernel = build("cpp")()
    return {"py_node_wall_us": py_wall * 1e6, "cpp_node_wall_us": cpp_wall * 1e6,
            "py_kernel_us": py_kernel * 1e6, "cpp_kernel_us": cpp_kernel * 1e6,
            "overhead_kernel_us": (py_kernel - cpp_kernel) * 1e6, "overhead_wall_us": (py_wall - cpp_wall) * 1e6}


def run_node_cost(reps: int) -> Dict[str, float]:
    a32 = np.random.default_rng(1).random((1024, 1024, 3)).astype(np.float32)
    a64 = a32.astype(np.float64)
    f32 = median_time(lambda: mg.run_node("invert", {"image": a32}), reps)
    f64 = median_time(lambda: mg.run_node("invert", {"image": a64}), reps)
    copy = median_time(lambda: a32.copy(), reps)
    return {"float32_ms": f32 * 1e3, "float64_ms": f64 * 1e3, "numpy_copy_ms": copy * 1e3}


def main(argv: List[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="matgraph Python benchmarks")
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--csv", type=pathlib.Path, default=REPO / "bench" / "results" / "python.csv")
    a = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as out:
        flow = default_flow(a.reps, out)
    print(f"default flow: Python g.evaluate {flow['py_eval_s'] * 1e3:.1f} ms, CLI run {flow['cli_eval_s'] * 1e3:.1f} ms"
          f" (evaluation, median of {a.reps}); ratio {flow['ratio']:.3f}; process wall: CLI"
          f" {flow['cli_wall_s'] * 1e3:.1f} ms, Python load+evaluate {flow['py_wall_s'] * 1e3:.1f} ms")
    rows += [("default_flow", k, v) for k, v in flow.items()]
    ov = node_overhead(max(a.reps, 15))
    print(f"trivial Python node: kernel {ov['py_kernel_us']:.1f} us per call vs C++ levels {ov['cpp_kernel_us']:.1f} us "
          f"(overhead {ov['overhead_kernel_us']:.1f} us); per node in a chain of 64, wall "
          f"{ov['py_node_wall_us']:.1f} us vs {ov['cpp_node_wall_us']:.1f} us (overhead {ov['overhead_wall_us']:.1f} us)")
    rows += [("python_node", k, v) for k, v in ov.items()]
    rn = run_node_cost(max(a.reps, 15))
    print(f"run_node invert 1024^2 RGB: float32 {rn['float32_ms']:.2f} ms, float64 {rn['float64_ms']:.2f} ms "
          f"(converted), numpy copy of the input alone {rn['numpy_copy_ms']:.2f} ms")
    rows += [("run_node_1024", k, v) for k, v in rn.items()]
    a.csv.parent.mkdir(parents=True, exist_ok=True)
    with open(a.csv, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["benchmark", "metric", "value"])
        w.writerows(rows)
    print(f"wrote {a.csv}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
