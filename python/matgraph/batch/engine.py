"""The batch on Dask distributed: a LocalCluster of worker processes by default, or a running scheduler.

Each item is one Dask task (make the material, previews, render whole) or, with tiles, a chain: the material,
one task per tile, then the merge, which also writes the hash. The chain is driven from here: the tile tasks
are submitted when the material is done, without a data dependency on it, so the scheduler sends them to
whichever workers are free rather than to the one that made the material. Failed tasks are retried by Dask
(``retries``); the tasks of a worker that dies are rescheduled on the others. What an item does is item.py's,
in the worker process through the matgraph module, shared with the Slurm script.
"""
from __future__ import annotations

import json
import logging
import os
import sys
import time
import uuid
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from .item import (ItemError, Settings, attempts, finish, item_hash, is_done, make_material, render_tile,
                   tile_bands, _photometric_graph, _write_atomic)
from .manifest import Item, ManifestError, load_items


class BatchError(RuntimeError):
    """A batch that cannot run (no built-in flow, no scheduler, bad settings)."""


def find_default_flow() -> Optional[str]:
    """The file of the built-in flow of ``matgraph create``: $MATGRAPH_DEFAULT_FLOW, the source tree's
    samples/graphs/single_photo.json, or the copy installed with the package."""
    env = os.environ.get("MATGRAPH_DEFAULT_FLOW")
    here = Path(__file__).resolve()
    for p in ([env] if env else []) + [str(here.parents[3] / "samples/graphs/single_photo.json"),
                                       str(here.parent / "flow/single_photo.json")]:
        if p and os.path.isfile(p):
            return p
    return None


def check_sets(s: Settings, items: Sequence[Item]) -> None:
    """Every ``--set node.param=value`` names a node of the item's graph and a parameter of that node.
    Raises ManifestError naming the item, the node and the parameter."""
    import matgraph as mg

    graphs: Dict[str, Any] = {}

    def graph_for(item: Item) -> Any:
        if item.lights:
            return mg.Graph.from_json(json.dumps(_photometric_graph(item, "unused")), os.path.dirname(item.lights))
        path = s.graph or s.default_flow
        if path is None:
            return None
        if path not in graphs:
            graphs[path] = mg.Graph.load(path)
        return graphs[path]

    for item in items:
        overrides = list(s.sets) + list(item.sets)
        if not overrides:
            continue
        g = graph_for(item)
        for text in overrides:
            key, eq, _ = text.partition("=")
            node, dot, param = key.partition(".")
            if not eq or not dot or not node or not param:
                raise ManifestError(f"item '{item.name}': --set '{text}' is not node.param=value")
            if g is None:
                continue  # no flow file to check against: the CLI checks when the item runs
            if node not in g:
                raise ManifestError(f"item '{item.name}': --set '{text}': the graph has no node '{node}'")
            known = g.node(node).info.params
            if param not in known:
                raise ManifestError(f"item '{item.name}': --set '{text}': node '{node}' has no parameter "
                                    f"'{param}' (known: {', '.join(sorted(known))})")


def _whole_item(s: Settings, item: Item, digest: str) -> Dict[str, Any]:
    return finish(s, item, digest, make_material(s, item))


def _settings(out: str, graph: Optional[str], sets: Sequence[str], preview: bool, render: Optional[str], spp: int,
              tiles: int, threads: int) -> Settings:
    if graph and not os.path.isfile(graph):
        raise ManifestError(f"--graph '{graph}' does not exist")
    if render and not os.path.isfile(render):
        raise ManifestError(f"--render '{render}' does not exist")
    if spp < 1 or tiles < 1:
        raise ManifestError("--spp and --tiles must be at least 1")
    flow = find_default_flow()
    if not graph and not flow:
        raise BatchError("the built-in flow's file (samples/graphs/single_photo.json, installed with the package) "
                         "was not found: set MATGRAPH_DEFAULT_FLOW or give --graph")
    return Settings(out=os.path.abspath(out), graph=os.path.abspath(graph) if graph else None, sets=tuple(sets),
                    preview=preview, scene=os.path.abspath(render) if render else None, spp=spp, tiles=tiles,
                    threads=threads, default_flow=flow)


_SERVER_PRELOAD = ["distributed", "numpy", "matgraph.batch.item"]


def _start_worker_server_early() -> None:
    """Starts the server that local workers are forked from before the batch is checked and hashed, and
    before this process imports distributed, so that the server's imports overlap that work instead of
    delaying the cluster. A batch refused later leaves nothing behind: the server exits with this process."""
    import multiprocessing
    from multiprocessing import forkserver

    multiprocessing.get_context("forkserver").set_forkserver_preload(_SERVER_PRELOAD)
    if not _fork_the_server_from_here():
        forkserver.ensure_running()


def _may_fork_here() -> bool:
    """Forking this process is safe when nothing here has started a thread since matgraph was imported: no
    Python thread and no native one (a thread pool of matgraph's, TBB's or a library's that has run work),
    whose locks and queues a forked copy would inherit half-held."""
    import threading

    import matgraph as mg

    if threading.active_count() != 1:
        return False
    now = mg._native_thread_count()
    return now >= 0 and now == mg._NATIVE_THREADS_AT_IMPORT


def _fork_the_server_from_here() -> bool:
    """The worker server as a fork of this process rather than a new interpreter: this process has imported
    numpy and matgraph already (about 0.6 s of the ~1 s a new server spends importing; what is left,
    distributed, the server imports while this process does too), so the first worker starts that much
    sooner. Plays the part of multiprocessing's own ForkServer.ensure_running (same server loop, same
    protocol, its state filled in here). False, and nothing started, when forking is not safe here or
    multiprocessing is not the one this was written against; the caller then spawns the server as usual."""
    import socket
    from multiprocessing import connection, forkserver, resource_tracker, util

    fs = getattr(forkserver, "_forkserver", None)
    needed = ("_lock", "_forkserver_pid", "_forkserver_address", "_forkserver_alive_fd")
    if fs is None or not all(hasattr(fs, a) for a in needed) or not hasattr(os, "fork") or not _may_fork_here():
        return False
    with fs._lock:
        if fs._forkserver_pid is not None:
            return True  # one runs already (an earlier batch of this process)
        resource_tracker.ensure_running()
        with socket.socket(socket.AF_UNIX) as listener:
            address = connection.arbitrary_address("AF_UNIX")
            listener.bind(address)
            if not util.is_abstract_socket_namespace(address):
                os.chmod(address, 0o600)
            listener.listen()
            # The server's end of the "alive" pipe: it exits when every holder of the write end has gone.
            alive_r, alive_w = os.pipe()
            sys.stdout.flush()
            sys.stderr.flush()
            pid = os.fork()
            if pid == 0:
                _serve_forks(fs, listener.fileno(), alive_r, alive_w)  # does not return
            os.close(alive_r)
        fs._forkserver_address = address
        fs._forkserver_alive_fd = alive_w
        fs._forkserver_pid = pid
    return True


def _serve_forks(fs: Any, listener_fd: int, alive_r: int, alive_w: int) -> None:
    """The forked server's life: multiprocessing's server loop with the batch's preload, then _exit (never
    this process's atexit handlers or buffers, which belong to the batch that forked it)."""
    import platform
    import threading
    import traceback
    from multiprocessing import forkserver

    code = 0
    try:
        os.close(alive_w)
        fs._lock = threading.Lock()  # the parent held it while forking; the workers inherit this copy
        # Each worker would otherwise run `uname -p` (distributed asks for the processor as it starts):
        # the answer, asked once here, is inherited.
        platform.uname().processor
        forkserver.main(listener_fd, alive_r, list(_SERVER_PRELOAD))
    except SystemExit:
        pass
    except BaseException:
        traceback.print_exc()
        code = 1
    finally:
        os._exit(code)


def _fork_workers_from_a_server() -> None:
    """Local worker processes are forked from a server process that has imported distributed and matgraph
    once, rather than spawned (a fresh interpreter importing both, ~269 shared libraries, per worker): a
    worker starts in a fraction of a second. Nothing of matgraph's runs in the server (only the idle threads
    some libraries start as they load exist there), so forking it is safe."""
    import multiprocessing

    import dask
    from distributed import utils

    dask.config.set({"distributed.worker.multiprocessing-method": "forkserver",
                     # The statistical profiler (a stack sample of every worker thread each 10 ms) and the
                     # system monitor feed the dashboard, which a local batch does not start; with every core
                     # busy their CPU comes out of the items'. The workers get this config from their nanny.
                     "distributed.worker.profile.enabled": False,
                     "distributed.admin.system-monitor.interval": "2s",
                     # The rest of the periodic bookkeeping, five servers (scheduler, two nannies, two
                     # workers) at 10-50 Hz each, at rates a batch of second-long items does not notice:
                     # 0.4-0.5 s less CPU over a 10 s two-worker batch on 2 cores. The active memory
                     # manager moves replicas of large results; an item's result is a small dict.
                     "distributed.admin.tick.interval": "500ms",
                     "distributed.worker.memory.monitor-interval": "500ms",
                     "distributed.scheduler.work-stealing-interval": "500ms",
                     "distributed.deploy.cluster-repr-interval": "10s",
                     "distributed.scheduler.active-memory-manager.start": False})
    ctx = utils.get_mp_context()  # sets distributed's own preload list the first time
    ctx.set_forkserver_preload(_SERVER_PRELOAD)  # for a server not started yet (else it keeps its own)
    assert ctx is multiprocessing.get_context("forkserver")


def _client(workers: Optional[int], scheduler: Optional[str], n_items: int, threads: int = 0):
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            # A running cluster's workers: one matgraph thread each unless told (start them --nthreads 1).
            return Client(scheduler, timeout="20s"), None, threads if threads > 0 else 1
        except OSError as e:
            raise BatchError(f"cannot reach the Dask scheduler {scheduler}: {e}") from None
    cores = os.cpu_count() or 1
    n = max(1, min(workers or cores, max(1, n_items)))
    _fork_workers_from_a_server()
    # One task per worker process at a time; each process caps matgraph at the cores that leave (unless told):
    # workers x threads = cores, so the machine is not oversubscribed. The workers import matgraph as they
    # start (preload), all at once, rather than in their first task.
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR, preload=["matgraph.batch.item"])
    return Client(cluster), cluster, threads if threads > 0 else max(1, cores // n)


def run(source: str, out: str, *, graph: Optional[str] = None, sets: Sequence[str] = (), preview: bool = False,
        render: Optional[str] = None, spp: int = 16, tiles: int = 1, workers: Optional[int] = None,
        scheduler: Optional[str] = None, retries: int = 1, progress: bool = True,
        threads: int = 0) -> Dict[str, Any]:
    """Makes ``OUT/NAME.material`` for every item of ``source`` (a folder of photos or a JSON/CSV manifest),
    with ``preview`` its sheet and object preview, with ``render`` (a scene file) its EXR and PNG at ``spp``,
    split into ``tiles`` tasks merged bit-identically. ``threads``: matgraph threads per worker process (0:
    the machine's cores over the local workers, so they fit; 1 per worker of a running scheduler). Items
    already done (same hash) are skipped; a failing item is retried ``retries`` times, then reported.
    Returns the report (also written to OUT/report.json): ``{"ok": bool, "items": [{name, status, seconds,
    worker, threads, attempts, error}], ...}``; ``ok`` only when every item is done or skipped. Raises
    ManifestError / BatchError before any work when the batch is bad.
    """
    t_start = time.time()
    if threads < 0:
        raise ManifestError("--threads must be at least 0 (0: fit the cores)")
    if not scheduler:
        _start_worker_server_early()
    items = load_items(source)
    s = _settings(out, graph, sets, preview, render, spp, tiles, 0)
    check_sets(s, items)
    os.makedirs(s.out, exist_ok=True)
    digests = {it.name: item_hash(s, it) for it in items}
    rows: Dict[str, Dict[str, Any]] = {}
    pending = []
    for it in items:
        if is_done(s, it, digests[it.name]):
            rows[it.name] = _row("skipped")
        else:
            pending.append(it)

    client = cluster = None
    interrupted = False
    try:
        if pending:
            client, cluster, per_worker = _client(workers, scheduler, len(pending), threads)
            s = Settings(**{**s.__dict__, "threads": per_worker})
            _submit_and_wait(client, s, pending, digests, retries, rows, progress, len(items) - len(pending))
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    if interrupted:  # items that completed while the interrupt arrived have their hash: they are done
        for it in items:
            if it.name not in rows and is_done(s, it, digests[it.name]):
                rows[it.name] = _row("done")
    return _report(s, items, rows, time.time() - t_start, interrupted)


class _Chain:
    """One item's tasks with tiles: the material, then the tiles (submitted once it is done), then the merge."""

    def __init__(self, item: Item) -> None:
        self.item = item
        self.material: Optional[Dict[str, Any]] = None
        self.tiles: List[Any] = []  # the tile futures
        self.tiles_done = 0


def _submit_and_wait(client, s: Settings, pending: List[Item], digests: Dict[str, str], retries: int,
                     rows: Dict[str, Dict[str, Any]], progress: bool, skipped: int) -> None:
    from distributed import as_completed

    run_id = uuid.uuid4().hex[:8]
    tiled = bool(s.scene and s.tiles > 1)
    n_tiles = len(tile_bands(s)) if tiled else 0
    step_of: Dict[Any, _Chain] = {}  # every outstanding future -> its item's chain
    final: Dict[Any, Item] = {}  # futures whose result is the item's row
    for it in pending:
        key = f"{it.name}-{run_id}"
        if tiled:
            f = client.submit(make_material, s, it, key=f"material-{key}", retries=retries, pure=False)
            step_of[f] = _Chain(it)
        else:
            f = client.submit(_whole_item, s, it, digests[it.name], key=f"item-{key}", retries=retries, pure=False)
            final[f] = it
    bar = _progress_bar(len(pending) + skipped, skipped, progress)
    outstanding = as_completed(list(step_of) + list(final))

    def fail(it: Item, e: BaseException) -> None:
        rows[it.name] = _row("failed", error=str(e) or repr(e))
        if bar:
            bar.update(1)

    try:
        for f in outstanding:
            if f in final:
                it = final.pop(f)
                try:
                    r = f.result()
                    rows[it.name] = _row("done", r["seconds"], r["worker"], r["threads"])
                    if bar:
                        bar.update(1)
                except Exception as e:  # the item's error, after Dask's retries
                    fail(it, e)
                continue
            chain = step_of.pop(f, None)
            if chain is None or chain.item.name in rows:  # a step of an item that failed already
                continue
            if f.status != "finished":  # failed after its retries (or cancelled): the item fails
                for g in [g for g, c in step_of.items() if c is chain]:
                    g.cancel()
                    step_of.pop(g)
                fail(chain.item, f.exception() if f.status == "error" else RuntimeError(f"{f.key}: {f.status}"))
                continue
            key = f"{chain.item.name}-{run_id}"
            if chain.material is None:  # the material is done: its tiles go to whichever workers are free
                chain.material = f.result()
                for k in range(n_tiles):
                    g = client.submit(render_tile, s, chain.item, k, key=f"tile{k}-{key}", retries=retries,
                                      pure=False, priority=1)
                    chain.tiles.append(g)
                    step_of[g] = chain
                    outstanding.add(g)
                continue
            chain.tiles_done += 1
            if chain.tiles_done == len(chain.tiles):
                # The merge gets the tile futures: the parts go from worker to worker, not through here.
                g = client.submit(finish, s, chain.item, digests[chain.item.name], chain.material, *chain.tiles,
                                  key=f"merge-{key}", retries=retries, pure=False, priority=2)
                final[g] = chain.item
                outstanding.add(g)
    except KeyboardInterrupt:
        client.cancel(list(step_of) + list(final))
        raise
    finally:
        if bar:
            bar.close()


def _progress_bar(total: int, initial: int, enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, initial=initial, unit="item", file=sys.stderr, dynamic_ncols=True)


def _row(status: str, seconds: float = 0.0, worker: str = "", threads: int = 0, error: str = "") -> Dict[str, Any]:
    """One item's report entry, before its name and attempts are added."""
    return {"status": status, "seconds": seconds, "worker": worker, "threads": threads, "error": error}


def _report(s: Settings, items: Sequence[Item], rows: Dict[str, Dict[str, Any]], seconds: float,
            interrupted: bool) -> Dict[str, Any]:
    entries = []
    for it in items:
        row = rows.get(it.name) or _row("cancelled", error="the batch was interrupted")
        entries.append({"name": it.name, **row, "attempts": attempts(s, it)})
    counts: Dict[str, int] = {}
    for e in entries:
        counts[e["status"]] = counts.get(e["status"], 0) + 1
    report = {"format": "matgraph.batch.report", "version": 1, "ok": not interrupted and
              all(e["status"] in ("done", "skipped") for e in entries), "interrupted": interrupted,
              "seconds": seconds, "counts": counts, "items": entries}
    _write_atomic(os.path.join(s.out, "report.json"), json.dumps(report, indent=2) + "\n")
    return report


def run_one(source: str, out: str, index: int, *, graph: Optional[str] = None, sets: Sequence[str] = (),
            preview: bool = False, render: Optional[str] = None, spp: int = 16, threads: int = 0) -> Dict[str, Any]:
    """Item number ``index`` (0-based, in manifest order) in this process, without Dask: the Slurm array-job
    path (samples/slurm/). The same checks, hash and steps as :func:`run`; a tiled render is rendered whole
    (the image is the same). Writes and returns the item's report entry (OUT/.reports/NAME.json)."""
    items = load_items(source)
    if not 0 <= index < len(items):
        raise ManifestError(f"--index {index}: the batch has {len(items)} items (0..{len(items) - 1})")
    s = _settings(out, graph, sets, preview, render, spp, 1, threads or (os.cpu_count() or 1))
    item = items[index]
    check_sets(s, [item])
    os.makedirs(s.out, exist_ok=True)
    t0 = time.time()
    try:
        from .item import run_item
        row = run_item(s, item)
        row["error"] = ""
    except ItemError as e:
        row = _row("failed", time.time() - t0, error=str(e))
    entry = {"name": item.name, **row, "attempts": attempts(s, item)}
    os.makedirs(os.path.join(s.out, ".reports"), exist_ok=True)
    _write_atomic(os.path.join(s.out, ".reports", item.name + ".json"), json.dumps(entry, indent=2) + "\n")
    return entry


def summary_line(report: Dict[str, Any]) -> str:
    c = report["counts"]
    parts = [f"{c.get(k, 0)} {k}" for k in ("done", "skipped", "failed", "cancelled") if c.get(k)]
    return f"matgraph batch: {len(report['items'])} items: {', '.join(parts)} in {report['seconds']:.1f} s"
