"""One item's work, shared by the Dask engine and the Slurm array-job script (samples/slurm/).

An item is done when its hash file ``OUT/NAME.hash`` holds the hash of everything that decides its outputs
(photos, lights file, graph, overrides, preview and render settings, matgraph's version). The hash file is
written last, after every output is in place (each output is written atomically by the matgraph CLI), and is
removed before an item is redone: an interrupted item is never taken for a finished one.

Test hooks (environment, read by the process doing the work): ``MATGRAPH_BATCH_FAULT=NAME:N`` makes the first
N attempts of item NAME fail; ``MATGRAPH_BATCH_SLOW=SECONDS`` sleeps that long at the start of every item.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import socket
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Dict, List, Optional, Sequence, Tuple

from .manifest import Item

HASH_FORMAT = "matgraph.batch.1"


class ItemError(RuntimeError):
    """An item failed: the message names the item, the step and the CLI's error."""


@dataclass(frozen=True)
class Settings:
    """What every item of a batch shares (picklable: it travels to the workers)."""

    out: str
    cli: str
    graph: Optional[str] = None
    sets: Tuple[str, ...] = ()
    preview: bool = False
    scene: Optional[str] = None
    spp: int = 16
    tiles: int = 1
    threads: int = 1  #: threads of each matgraph command (so workers x threads fit the machine)
    default_flow: Optional[str] = None  #: the built-in flow's file, for the hash and the --set check
    extra: Dict[str, Any] = field(default_factory=dict)


# ---- paths -------------------------------------------------------------------------------------------------
def material_dir(s: Settings, item: Item) -> str:
    return os.path.join(s.out, item.name + ".material")


def hash_file(s: Settings, item: Item) -> str:
    return os.path.join(s.out, item.name + ".hash")


def outputs(s: Settings, item: Item) -> List[str]:
    """Every output of an item (the hash file aside)."""
    base = os.path.join(s.out, item.name)
    out = [material_dir(s, item)]
    if s.preview:
        out += [base + ".sheet.png", base + ".object.png"]
    if s.scene:
        out += [base + ".exr", base + ".png"]
    return out


def parts_dir(s: Settings, item: Item) -> str:
    return os.path.join(s.out, ".parts", item.name)


# ---- the hash ----------------------------------------------------------------------------------------------
@lru_cache(maxsize=8)
def cli_version(cli: str) -> str:
    try:
        r = subprocess.run([cli, "--version"], capture_output=True, text=True, timeout=60)
        return r.stdout.strip()
    except OSError as e:
        raise ItemError(f"cannot run the matgraph CLI '{cli}': {e}") from None


def _file_digest(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def item_hash(s: Settings, item: Item) -> str:
    """The content hash of an item: equal hashes mean equal outputs."""
    graph = s.graph or s.default_flow
    doc = {
        "format": HASH_FORMAT,
        "matgraph": cli_version(s.cli),
        "photos": [_file_digest(p) for p in item.photos],
        "lights": _file_digest(item.lights) if item.lights else None,
        "graph": _file_digest(graph) if graph and not item.lights else None,
        "sets": list(s.sets) + list(item.sets),
        "preview": s.preview,
        # Tiles do not change a render (merges are bit-identical), so they are not part of the hash.
        "render": [_file_digest(s.scene), s.spp] if s.scene else None,
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def is_done(s: Settings, item: Item, digest: Optional[str] = None) -> bool:
    """True when the item's hash file matches and every output exists."""
    try:
        with open(hash_file(s, item), encoding="utf-8") as f:
            stored = f.read().strip()
    except OSError:
        return False
    return stored == (digest or item_hash(s, item)) and all(os.path.exists(p) for p in outputs(s, item))


def _write_atomic(path: str, text: str) -> None:
    tmp = f"{os.path.dirname(path) or '.'}/.{os.path.basename(path)}.tmp-{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


# ---- steps -------------------------------------------------------------------------------------------------
def _cli(s: Settings, item: Item, step: str, args: Sequence[str]) -> None:
    r = subprocess.run([s.cli, *args], capture_output=True, text=True)
    if r.returncode != 0:
        tail = "\n".join((r.stderr or r.stdout).strip().splitlines()[-5:])
        raise ItemError(f"item '{item.name}': {step} failed (exit {r.returncode}): {tail}")


def _photometric_graph(item: Item, out_dir: str) -> Dict[str, Any]:
    """photos -> photometric_stereo -> normal_integrate -> material_assemble -> save_material (as
    samples/multi_photo/multi_photo.json, with this item's photos and lights file)."""
    nodes: Dict[str, Any] = {}
    for i, p in enumerate(item.photos):
        nodes[f"photo_{i}"] = {"type": "load_image", "params": {"file": p, "kind": "color"}}
    nodes["ps"] = {"type": "photometric_stereo", "inputs": {"images": [f"photo_{i}.image" for i in range(len(item.photos))]},
                   "params": {"lights": item.lights}}
    nodes["height"] = {"type": "normal_integrate", "inputs": {"normal": "ps.normal"},
                       "params": {"method": "dct", "normalize": True}}
    nodes["material"] = {"type": "material_assemble", "inputs": {"diffuse": "ps.albedo", "height": "height.height"},
                         "params": {"depth": 0.03}}
    nodes["save"] = {"type": "save_material", "inputs": {"material": "material.material"}, "params": {"dir": out_dir}}
    return {"matgraph_graph": 1, "nodes": nodes, "outputs": {"saved": "save.dir"}}


def _sets(s: Settings, item: Item) -> List[str]:
    args: List[str] = []
    for v in list(s.sets) + list(item.sets):
        args += ["--set", v]
    return args


def _attempt(s: Settings, item: Item) -> int:
    """Counts this attempt (OUT/.attempts/NAME, one line each) and applies MATGRAPH_BATCH_FAULT."""
    d = os.path.join(s.out, ".attempts")
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, item.name), "a", encoding="utf-8") as f:
        f.write(f"{worker_name()} {time.time():.3f}\n")
    with open(os.path.join(d, item.name), encoding="utf-8") as f:
        n = sum(1 for _ in f)
    fault = os.environ.get("MATGRAPH_BATCH_FAULT", "")
    if ":" in fault:
        name, count = fault.rsplit(":", 1)
        if name == item.name and n <= int(count):
            raise ItemError(f"item '{item.name}': injected fault (MATGRAPH_BATCH_FAULT) on attempt {n}")
    slow = float(os.environ.get("MATGRAPH_BATCH_SLOW", "0") or 0)
    if slow > 0:
        time.sleep(slow)
    return n


def attempts(s: Settings, item: Item) -> int:
    try:
        with open(os.path.join(s.out, ".attempts", item.name), encoding="utf-8") as f:
            return sum(1 for _ in f)
    except OSError:
        return 0


def worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def make_material(s: Settings, item: Item) -> Dict[str, Any]:
    """The material (and with Settings.preview its sheet and object preview) of one item. Does not write the
    hash file: finish() does, once the render (if any) is in place too."""
    t0 = time.time()
    _attempt(s, item)
    try:
        os.remove(hash_file(s, item))
    except FileNotFoundError:
        pass
    os.makedirs(s.out, exist_ok=True)
    mat = material_dir(s, item)
    threads = ["--threads", str(s.threads)]
    if item.lights:
        with tempfile.TemporaryDirectory(prefix="matgraph-batch-") as tmp:
            graph = os.path.join(tmp, "photometric.json")
            with open(graph, "w", encoding="utf-8") as f:
                json.dump(_photometric_graph(item, os.path.abspath(mat)), f)
            _cli(s, item, "matgraph run (photometric stereo)",
                 ["run", graph, "--output", "saved", "--quiet", *threads, *_sets(s, item)])
    else:
        graph_args = ["--graph", s.graph] if s.graph else []
        _cli(s, item, "matgraph create", ["create", item.photos[0], "-o", mat, "--quiet", *graph_args, *threads,
                                          *_sets(s, item)])
    if s.preview:
        base = os.path.join(s.out, item.name)
        _cli(s, item, "matgraph preview", ["preview", mat, "-o", base + ".sheet.png", "--object", base + ".object.png"])
    return {"seconds": time.time() - t0, "worker": worker_name()}


def scene_size(scene: str) -> Tuple[int, int]:
    """The image size of a scene file (matgraph's defaults where it gives none)."""
    with open(scene, encoding="utf-8") as f:
        doc = json.load(f)
    im = doc.get("image", {}) if isinstance(doc, dict) else {}
    return int(im.get("width", 256)), int(im.get("height", 256))


def tile_rows(s: Settings) -> List[Tuple[int, int, int, int]]:
    """The tiles of a split render: Settings.tiles bands of rows (X0, Y0, X1, Y1)."""
    w, h = scene_size(s.scene)
    k = max(1, min(s.tiles, h))
    return [(0, h * i // k, w, h * (i + 1) // k) for i in range(k)]


def render_tile(s: Settings, item: Item, tile: int, *after: Any) -> Dict[str, Any]:
    """Renders tile number `tile` of the item's render into OUT/.parts/NAME/ (`after`: the material step's
    result, so Dask runs this once the material exists)."""
    t0 = time.time()
    x0, y0, x1, y1 = tile_rows(s)[tile]
    os.makedirs(parts_dir(s, item), exist_ok=True)
    part = os.path.join(parts_dir(s, item), f"tile_{tile}.exr")
    _cli(s, item, f"matgraph render (tile {tile})",
         ["render", s.scene, "--material", material_dir(s, item), "-o", part, "--spp", str(s.spp),
          "--tile", f"{x0},{y0},{x1},{y1}", "--threads", str(s.threads), "--quiet"])
    return {"seconds": time.time() - t0, "worker": worker_name(), "part": part}


def finish(s: Settings, item: Item, digest: str, *steps: Dict[str, Any]) -> Dict[str, Any]:
    """The last step of an item: renders the whole image (no tiles) or merges the tiles' parts, then writes
    the hash file. `steps` are the earlier steps' results (their seconds are added up)."""
    t0 = time.time()
    base = os.path.join(s.out, item.name)
    if s.scene:
        parts = [st["part"] for st in steps if "part" in st]
        if parts:
            _cli(s, item, "matgraph merge", ["merge", *parts, "-o", base + ".exr", "--png", base + ".png", "--quiet"])
            shutil.rmtree(parts_dir(s, item), ignore_errors=True)
        else:
            _cli(s, item, "matgraph render",
                 ["render", s.scene, "--material", material_dir(s, item), "-o", base + ".exr", "--png", base + ".png",
                  "--spp", str(s.spp), "--threads", str(s.threads), "--quiet"])
    missing = [p for p in outputs(s, item) if not os.path.exists(p)]
    if missing:
        raise ItemError(f"item '{item.name}': outputs missing after the run: {missing}")
    _write_atomic(hash_file(s, item), digest + "\n")
    seconds = time.time() - t0 + sum(st.get("seconds", 0.0) for st in steps)
    workers = sorted({st["worker"] for st in steps if "worker" in st} | {worker_name()})
    return {"status": "done", "seconds": seconds, "worker": ", ".join(workers)}


def run_item(s: Settings, item: Item, digest: Optional[str] = None) -> Dict[str, Any]:
    """An item from start to end in this process (the Slurm path, and the engine's when there are no tiles):
    skipped when its hash matches; the render, if any, whole (bit-identical to a tiled one)."""
    digest = digest or item_hash(s, item)
    if is_done(s, item, digest):
        return {"status": "skipped", "seconds": 0.0, "worker": worker_name()}
    return finish(s, item, digest, make_material(s, item))
