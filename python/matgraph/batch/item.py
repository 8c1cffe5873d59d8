"""One item's work, shared by the Dask engine and the Slurm array-job script (samples/slurm/).

Every step runs in the calling process through the matgraph module (no CLI process per step): the creation
flow or the photometric graph (Graph.evaluate, whose save_material node writes the folder atomically), the
previews (written atomically through write_preview), renders and merges (render, merge_parts). A worker
process keeps the loaded scene of its last renders, so the tiles of one image load it once per process.

An item is done when its hash file ``OUT/NAME.hash`` holds the hash of everything that decides its outputs
(photos, lights file, graph, overrides, preview and render settings, matgraph's version). The hash file is
written last, after every output is in place (each output is written atomically), and is removed before an
item is redone: an interrupted item is never taken for a finished one.

Test hooks (environment, read by the process doing the work): ``MATGRAPH_BATCH_FAULT=NAME:N`` makes the first
N attempts of item NAME fail; ``MATGRAPH_BATCH_SLOW=SECONDS`` sleeps that long at the start of every item.
"""
from __future__ import annotations

import hashlib
import json
import os
import socket
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Tuple

import matgraph as mg

from .manifest import Item

HASH_FORMAT = "matgraph.batch.1"


class ItemError(RuntimeError):
    """An item failed: the message names the item, the step and matgraph's error."""


@dataclass(frozen=True)
class Settings:
    """What every item of a batch shares (picklable: it travels to the workers)."""

    out: str
    graph: Optional[str] = None
    sets: Tuple[str, ...] = ()
    preview: bool = False
    scene: Optional[str] = None
    spp: int = 16
    tiles: int = 1
    threads: int = 1  #: matgraph threads of the process doing an item (so workers x threads fit the machine)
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


# ---- the hash ----------------------------------------------------------------------------------------------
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
        "matgraph": mg.core_version,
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
def _step(item: Item, step: str, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """Runs one matgraph call, turning its error into an ItemError naming the item and the step."""
    try:
        return fn(*args, **kwargs)
    except (mg.Error, OSError, ValueError, TypeError) as e:
        raise ItemError(f"item '{item.name}': {step} failed: {e}") from None


_threads_now: Optional[int] = None


def _use_threads(n: int) -> None:
    """Caps this process's matgraph threads at n (once per change: it is process-wide)."""
    global _threads_now
    if n != _threads_now:
        mg.set_threads(max(0, n))
        _threads_now = n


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


def _flow_graph(s: Settings, item: Item, mat: str) -> Tuple[str, "mg.Graph"]:
    """The item's creation graph with its photo, output folder and overrides set (what `matgraph create`
    or `matgraph run` of the photometric graph would run), and the step's name for errors."""
    if item.lights:
        step = "matgraph run (photometric stereo)"
        doc = json.dumps(_photometric_graph(item, os.path.abspath(mat)))
        g = _step(item, step, mg.Graph.from_json, doc, os.path.dirname(os.path.abspath(item.lights)))
    else:
        step = "matgraph create"
        flow = s.graph or s.default_flow
        if not flow:
            raise ItemError(f"item '{item.name}': {step}: the built-in flow's file was not found")
        g = _step(item, step, mg.Graph.load, flow)
        if "photo" not in g or "save" not in g:
            raise ItemError(f"item '{item.name}': {step}: the flow graph needs a 'photo' (load_image) and a "
                            "'save' (save_material) node")
        g.node("photo")["file"] = os.path.abspath(item.photos[0])
        g.node("save")["dir"] = os.path.abspath(mat)
    for text in list(s.sets) + list(item.sets):
        _step(item, step, g.set_from_string, text)
    return step, g


def _write_previews(item: Item, mat: str, base: str) -> None:
    m = _step(item, "matgraph preview", mg.load_material, mat)
    _step(item, "matgraph preview", lambda: mg.write_preview(mg.preview_sheet(m), base + ".sheet.png"))
    _step(item, "matgraph preview", lambda: mg.write_preview(mg.object_preview(m), base + ".object.png"))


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
    _use_threads(s.threads)
    _attempt(s, item)
    try:
        os.remove(hash_file(s, item))
    except FileNotFoundError:
        pass
    os.makedirs(s.out, exist_ok=True)
    mat = material_dir(s, item)
    step, g = _flow_graph(s, item, mat)
    _step(item, step, g.evaluate, "save.dir", threads=s.threads)
    if s.preview:
        _write_previews(item, mat, os.path.join(s.out, item.name))
    return {"seconds": time.time() - t0, "worker": worker_name()}


# ---- renders -----------------------------------------------------------------------------------------------
#: Bands of rows per tile task: a task renders every tiles-th band, so each task gets rows from the whole
#: image (sky and ground, sphere and background) and the tasks cost about the same.
BANDS_PER_TILE = 4

_scenes: "OrderedDict[Tuple[Any, ...], Any]" = OrderedDict()


def _scene(s: Settings, item: Item) -> Any:
    """The item's scene with its material, loaded once per process and material (the last two kept)."""
    mat = material_dir(s, item)
    st = os.stat(os.path.join(mat, "material.json"))  # a material written again is a new file
    key = (s.scene, _file_digest(s.scene), mat, st.st_ino, st.st_mtime_ns)
    if key not in _scenes:
        m = _step(item, "matgraph render (material)", mg.load_material, mat)
        _scenes[key] = _step(item, "matgraph render (scene)", mg.load_scene, s.scene, m)
        while len(_scenes) > 2:
            _scenes.popitem(last=False)
    return _scenes[key]


def scene_size(scene: str) -> Tuple[int, int]:
    """The image size of a scene file (matgraph's defaults where it gives none)."""
    with open(scene, encoding="utf-8") as f:
        doc = json.load(f)
    im = doc.get("image", {}) if isinstance(doc, dict) else {}
    return int(im.get("width", 256)), int(im.get("height", 256))


def tile_bands(s: Settings) -> List[List[Tuple[int, int, int, int]]]:
    """The rectangles (X0, Y0, X1, Y1) each tile task renders: Settings.tiles tasks, each every tiles-th of
    tiles x BANDS_PER_TILE bands of rows (fewer where the image has fewer rows)."""
    w, h = scene_size(s.scene)
    k = max(1, min(s.tiles, h))
    n = min(k * BANDS_PER_TILE, h)
    bands = [(0, h * i // n, w, h * (i + 1) // n) for i in range(n)]
    return [bands[t::k] for t in range(k)]


def render_tile(s: Settings, item: Item, tile: int, *after: Any) -> Dict[str, Any]:
    """Renders tile task number `tile` of the item's render: its bands as Films with their sample sums, which
    Dask carries to the merge (pickled exactly). `after`: the material step's result, when the caller orders
    the steps through it."""
    t0 = time.time()
    _use_threads(s.threads)
    scene = _scene(s, item)
    films = []
    for rect in tile_bands(s)[tile]:
        step = f"matgraph render (tile {tile}, rows {rect[1]}..{rect[3] - 1})"
        films.append(_step(item, step, mg.render, scene, spp=s.spp, tile=rect, threads=s.threads, film=True))
    return {"seconds": time.time() - t0, "worker": worker_name(), "films": films}


def finish(s: Settings, item: Item, digest: str, *steps: Dict[str, Any]) -> Dict[str, Any]:
    """The last step of an item: renders the whole image (no tiles) or merges the tiles' parts, then writes
    the hash file. `steps` are the earlier steps' results (their seconds are added up)."""
    t0 = time.time()
    _use_threads(s.threads)
    base = os.path.join(s.out, item.name)
    if s.scene:
        parts = [f for st in steps for f in st.get("films", ())]
        if parts:
            film = _step(item, "matgraph merge", mg.merge_parts, parts)
            step = "matgraph merge"
        else:
            step = "matgraph render"
            film = _step(item, step, mg.render, _scene(s, item), spp=s.spp, threads=s.threads, film=True)
        _step(item, step, film.write, base + ".exr")
        _step(item, step, film.write, base + ".png")
    missing = [p for p in outputs(s, item) if not os.path.exists(p)]
    if missing:
        raise ItemError(f"item '{item.name}': outputs missing after the run: {missing}")
    _write_atomic(hash_file(s, item), digest + "\n")
    seconds = time.time() - t0 + sum(st.get("seconds", 0.0) for st in steps)
    workers = sorted({st["worker"] for st in steps if "worker" in st} | {worker_name()})
    return {"status": "done", "seconds": seconds, "worker": ", ".join(workers), "threads": mg.threads()}


def run_item(s: Settings, item: Item, digest: Optional[str] = None) -> Dict[str, Any]:
    """An item from start to end in this process (the Slurm path, and the engine's when there are no tiles):
    skipped when its hash matches; the render, if any, whole (bit-identical to a tiled one)."""
    digest = digest or item_hash(s, item)
    if is_done(s, item, digest):
        return {"status": "skipped", "seconds": 0.0, "worker": worker_name(), "threads": 0}
    return finish(s, item, digest, make_material(s, item))
