"""matgraph.batch on Dask's LocalCluster with 32x32 photos made here: skip and resume, retries, a worker killed
with SIGKILL, the report and exit code, bad manifests refused before any work, tiled renders merged exactly."""
import json
import os
import pathlib
import signal
import struct
import subprocess
import sys
import time
import zlib

import numpy as np
import pytest

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")  # tornado's, inside distributed

distributed = pytest.importorskip("distributed", reason="python3-distributed (scripts/setup-deps.sh)")

from matgraph import batch  # noqa: E402
from matgraph.__main__ import cli_path  # noqa: E402

FLAKY = "flaky"  # the item whose first attempt fails (MATGRAPH_BATCH_FAULT, set before the workers start)


def write_png(path, rgb):
    """An 8-bit RGB PNG from a (h, w, 3) uint8 array (zlib only, no imaging library needed)."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[y].tobytes() for y in range(h))

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
    pathlib.Path(path).write_bytes(png)


def photos(folder, names, seed=3):
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    for n in names:
        img = (rng.random((32, 32, 3)) * 200 + 30).astype(np.uint8)
        write_png(folder / f"{n}.png", img)
    return folder


SCENE = {"format": "matgraph.scene", "version": 1, "image": {"width": 12, "height": 10}, "render": {"spp": 2},
         "camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "fov": 30},
         "materials": [{"name": "m", "diffuse": [0.5, 0.5, 0.5]}],
         "objects": [{"shape": "sphere", "size": 1.2, "material": "m"}],
         "lights": [{"type": "directional", "direction": [0, 1, 1], "irradiance": 2}],
         "environment": {"type": "constant", "radiance": [0.2, 0.2, 0.2]}}


def scene(folder):
    (folder / "scene.json").write_text(json.dumps(SCENE))
    return folder / "scene.json"


@pytest.fixture(scope="module")
def cluster():
    """One LocalCluster for the module (two single-threaded worker processes), started with the fault hook."""
    os.environ["MATGRAPH_BATCH_FAULT"] = f"{FLAKY}:1"
    try:
        from distributed import LocalCluster
        c = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    finally:
        del os.environ["MATGRAPH_BATCH_FAULT"]
    yield c.scheduler_address
    c.close()


def by_name(report):
    return {e["name"]: e for e in report["items"]}


def test_bad_manifests_are_refused_before_any_work(tmp_path):
    src = photos(tmp_path / "in", ["a", "b"])
    out = tmp_path / "out"
    cases = [
        ({"items": [{"name": "a", "photo": "in/a.png"}, {"name": "x", "photo": "in/missing.png"}]}, "missing.png"),
        ({"items": [{"name": "a", "photo": "in/a.png"}, {"name": "a", "photo": "in/b.png"}]}, "duplicate item name 'a'"),
        ({"items": [{"name": "a", "photo": "in/a.png", "set": {"height.no_such": 1}}]}, "no parameter 'no_such'"),
        ({"items": [{"name": "a", "photo": "in/a.png", "set": ["nonode.x=1"]}]}, "no node 'nonode'"),
        ({"items": [{"name": "../evil", "photo": "in/a.png"}]}, "item name"),
    ]
    for doc, message in cases:
        m = tmp_path / "manifest.json"
        m.write_text(json.dumps(doc))
        with pytest.raises(batch.ManifestError, match=message.replace(".", r"\.").replace("(", r"\(")):
            batch.run(str(m), str(out), progress=False, scheduler="tcp://127.0.0.1:9")  # never reached
        assert not out.exists()
    with pytest.raises(batch.ManifestError, match="--threads"):
        batch.run(str(src), str(out), progress=False, threads=-1)
    assert not out.exists()
    # CSV too, and the command line's exit code 2 with the message.
    (tmp_path / "m.csv").write_text("name,photo\na,in/a.png\nb,in/nothere.png\n")
    r = subprocess.run([sys.executable, "-m", "matgraph.batch", str(tmp_path / "m.csv"), "-o", str(out)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "nothere.png" in r.stderr and "entry 2" in r.stderr
    r = subprocess.run([sys.executable, "-m", "matgraph.batch", str(src), "-o", str(out), "--set", "height.bogus=2"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "bogus" in r.stderr
    assert not out.exists()


def test_retry_report_skip_and_resume(tmp_path, cluster):
    src = photos(tmp_path / "in", ["a", "b", FLAKY])
    (src / "broken.png").write_bytes(b"not a png at all")
    out = tmp_path / "out"
    rep = batch.run(str(src), str(out), scheduler=cluster, retries=1, progress=False)
    items = by_name(rep)
    assert rep["ok"] is False
    assert [items[n]["status"] for n in ("a", "b", FLAKY)] == ["done"] * 3
    assert items[FLAKY]["attempts"] == 2  # failed once, done on the retry
    assert items["broken"]["status"] == "failed" and items["broken"]["attempts"] == 2
    assert "broken" in items["broken"]["error"] and "matgraph create" in items["broken"]["error"]
    assert items["a"]["worker"] and items["a"]["seconds"] > 0
    assert items["a"]["threads"] == 1  # a running cluster's workers: one matgraph thread each unless told
    assert items["broken"]["threads"] == 0
    assert json.loads((out / "report.json").read_text())["items"] == rep["items"]
    for n in ("a", "b", FLAKY):
        assert (out / f"{n}.material" / "material.json").exists() or any((out / f"{n}.material").iterdir())
        assert (out / f"{n}.hash").exists()
    assert not (out / "broken.hash").exists()

    # A rerun does only what is missing: the three done items are skipped, the broken one tried again.
    (src / "broken.png").unlink()
    rep = batch.run(str(src), str(out), scheduler=cluster, progress=False)
    assert rep["ok"] and {e["status"] for e in rep["items"]} == {"skipped"} and len(rep["items"]) == 3
    # A half-done item (its hash file never written) is redone; a changed photo too.
    (out / "b.hash").unlink()
    photos(src, ["a"], seed=11)
    rep = batch.run(str(src), str(out), scheduler=cluster, progress=False)
    assert {n: e["status"] for n, e in by_name(rep).items()} == {"a": "done", "b": "done", FLAKY: "skipped"}
    # Changing a parameter changes every item's hash; --threads sets each worker's matgraph threads.
    rep = batch.run(str(src), str(out), scheduler=cluster, sets=["height.blur=3"], progress=False, threads=2)
    assert {e["status"] for e in rep["items"]} == {"done"}
    assert {e["threads"] for e in rep["items"]} == {2}


def test_tiled_render_is_bit_identical_and_bad_parts_are_refused(tmp_path, cluster):
    src = photos(tmp_path / "in", ["tile"])
    sc = scene(tmp_path)
    out = tmp_path / "out"
    rep = batch.run(str(src), str(out), scheduler=cluster, render=str(sc), spp=3, tiles=3, progress=False)
    assert rep["ok"], rep
    assert (out / "tile.exr").exists() and (out / "tile.png").exists() and not (out / ".parts" / "tile").exists()
    cli = cli_path()
    whole = tmp_path / "whole.exr"
    subprocess.run([cli, "render", str(sc), "--material", str(out / "tile.material"), "-o", str(whole), "--spp", "3",
                    "--quiet"], check=True, timeout=120)
    # idiff with zero thresholds: any differing float fails.
    d = subprocess.run(["idiff", "-fail", "0", "-warn", "0", str(whole), str(out / "tile.exr")], capture_output=True,
                       text=True, timeout=60)
    assert d.returncode == 0, d.stdout + d.stderr
    # Parts of different renders are refused, naming the file.
    p1, p2 = tmp_path / "p1.exr", tmp_path / "p2.exr"
    subprocess.run([cli, "render", str(sc), "-o", str(p1), "--tile", "0,0,12,5", "--quiet"], check=True, timeout=60)
    subprocess.run([cli, "render", str(sc), "-o", str(p2), "--tile", "0,5,12,10", "--spp", "3", "--quiet"], check=True,
                   timeout=60)
    r = subprocess.run([cli, "merge", str(p1), str(p2), "-o", str(tmp_path / "m.exr")], capture_output=True, text=True)
    assert r.returncode == 1 and "p2.exr' is not a part of the same render" in r.stderr
    r = subprocess.run([cli, "merge", str(p1), "-o", str(tmp_path / "m.exr")], capture_output=True, text=True)
    assert r.returncode == 1 and "a part is missing" in r.stderr


def test_tile_tasks_cover_every_row_once_from_all_over_the_image(tmp_path):
    sc = scene(tmp_path)
    doc = dict(SCENE, image={"width": 40, "height": 64})
    sc.write_text(json.dumps(doc))
    s = batch.Settings(out=str(tmp_path), scene=str(sc), tiles=4)
    tasks = batch.item.tile_bands(s)
    assert len(tasks) == 4
    rows = sorted(y for t in tasks for (_, y0, _, y1) in t for y in range(y0, y1))
    assert rows == list(range(64))  # every row once
    for t in tasks:  # each task has bands in the top and the bottom half (balanced work)
        assert all(x0 == 0 and x1 == 40 for (x0, _, x1, _) in t)
        assert min(b[1] for b in t) < 32 <= max(b[1] for b in t)
    # Fewer rows than bands: still every row once, no empty band.
    sc.write_text(json.dumps(dict(SCENE, image={"width": 8, "height": 6})))
    tasks = batch.item.tile_bands(s)
    bands = [b for t in tasks for b in t]
    assert len(tasks) == 4 and sorted(b[1] for b in bands) == list(range(6)) and all(b[3] == b[1] + 1 for b in bands)


def test_in_process_items_equal_the_cli_outputs(tmp_path):
    """The Slurm path (one item in this process, --index) writes what `matgraph create`, `preview` and
    `render` write: the same material files, previews byte for byte, the render's pixels bit for bit."""
    src = photos(tmp_path / "in", ["p0", "p1"])
    sc = scene(tmp_path)
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "matgraph.batch", str(src), "-o", str(out), "--index", "1", "--preview",
                        "--render", str(sc), "--spp", "3", "--set", "height.blur=2", "--threads", "1"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "p1: done" in r.stderr, r.stderr
    assert json.loads((out / ".reports" / "p1.json").read_text())["status"] == "done"
    assert not (out / "p0.hash").exists() and (out / "p1.hash").exists()
    cli = cli_path()
    ref = tmp_path / "ref"
    subprocess.run([cli, "create", str(src / "p1.png"), "-o", str(ref / "p1.material"), "--set", "height.blur=2",
                    "--quiet"], check=True, timeout=120)
    subprocess.run([cli, "preview", str(ref / "p1.material"), "-o", str(ref / "sheet.png"), "--object",
                    str(ref / "object.png")], check=True, capture_output=True, timeout=120)
    subprocess.run([cli, "render", str(sc), "--material", str(ref / "p1.material"), "-o", str(ref / "r.exr"),
                    "--png", str(ref / "r.png"), "--spp", "3", "--quiet"], check=True, timeout=120)
    ours = sorted(p.name for p in (out / "p1.material").iterdir())
    assert ours == sorted(p.name for p in (ref / "p1.material").iterdir()) and "material.json" in ours
    for name in ours:
        a, b = out / "p1.material" / name, ref / "p1.material" / name
        if name.endswith(".exr"):  # EXR headers carry the time of writing; the pixels must be equal
            d = subprocess.run(["idiff", "-fail", "0", "-warn", "0", str(a), str(b)], capture_output=True, timeout=60)
            assert d.returncode == 0, name
        else:
            assert a.read_bytes() == b.read_bytes(), name
    assert (out / "p1.sheet.png").read_bytes() == (ref / "sheet.png").read_bytes()
    assert (out / "p1.object.png").read_bytes() == (ref / "object.png").read_bytes()
    d = subprocess.run(["idiff", "-fail", "0", "-warn", "0", str(ref / "r.exr"), str(out / "p1.exr")],
                       capture_output=True, text=True, timeout=60)
    assert d.returncode == 0, d.stdout
    # Run again: skipped (the hash is unchanged), exit 0; a failing item exits 1 and names its step.
    r = subprocess.run([sys.executable, "-m", "matgraph.batch", str(src), "-o", str(out), "--index", "1", "--preview",
                        "--render", str(sc), "--spp", "3", "--set", "height.blur=2"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0 and "p1: skipped" in r.stderr, r.stderr
    (src / "p0.png").write_bytes(b"not a png")
    r = subprocess.run([sys.executable, "-m", "matgraph.batch", str(src), "-o", str(out), "--index", "0"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and "item 'p0': matgraph create failed" in r.stderr and "p0.png" in r.stderr, r.stderr


def test_killed_worker_items_finish_elsewhere_and_exit_codes(tmp_path):
    src = photos(tmp_path / "in", [f"k{i}" for i in range(4)])
    (src / "zz.png").write_bytes(b"broken")
    out = tmp_path / "out"
    env = dict(os.environ, MATGRAPH_BATCH_SLOW="0.5")
    proc = subprocess.Popen([sys.executable, "-m", "matgraph.batch", str(src), "-o", str(out), "--workers", "2",
                             "--retries", "0", "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)
    # The attempts file names the worker process (host:pid) working on the item: kill it mid-item.
    attempts = out / ".attempts"
    deadline = time.time() + 40
    victim = None
    while victim is None and time.time() < deadline and proc.poll() is None:
        for f in sorted(attempts.glob("k*")) if attempts.is_dir() else []:
            line = f.read_text().split()
            if line:
                victim = (f.name, int(line[0].rsplit(":", 1)[1]))
                break
        time.sleep(0.02)
    assert victim, "no item started"
    os.kill(victim[1], signal.SIGKILL)
    _, err = proc.communicate(timeout=90)
    # The broken photo fails (exit 1, named); every other item is done, the killed one by another worker.
    assert proc.returncode == 1, err
    assert "4 done" in err and "1 failed" in err and "zz" in err
    items = by_name(json.loads((out / "report.json").read_text()))
    assert all(items[f"k{i}"]["status"] == "done" for i in range(4)), items
    assert items[victim[0]]["attempts"] >= 2
    assert str(victim[1]) not in items[victim[0]]["worker"]
    # Without the broken photo everything is done already: nothing runs, exit 0.
    (src / "zz.png").unlink()
    r = subprocess.run([sys.executable, "-m", "matgraph.batch", str(src), "-o", str(out), "--no-progress"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "4 skipped" in r.stderr, r.stderr


def test_ctrl_c_leaves_only_complete_items(tmp_path):
    src = photos(tmp_path / "in", ["c0", "c1", "c2"])
    out = tmp_path / "out"
    env = dict(os.environ, MATGRAPH_BATCH_SLOW="1.5")
    proc = subprocess.Popen([sys.executable, "-m", "matgraph.batch", str(src), "-o", str(out), "--workers", "1",
                             "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.time() + 40
    while time.time() < deadline and proc.poll() is None and not list((out / ".attempts").glob("c*")):
        time.sleep(0.02)
    time.sleep(0.5)  # mid-item: the worker is inside its first item
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    rep = json.loads((out / "report.json").read_text())
    assert rep["interrupted"] and not rep["ok"] and rep["counts"].get("cancelled", 0) >= 1
    for e in rep["items"]:
        done = (out / f"{e['name']}.hash").exists()
        assert (e["status"] == "done") == done
        if done:
            assert (out / f"{e['name']}.material").is_dir()


SERVER_PROBE = r"""
import multiprocessing, os, sys, threading, time
import numpy as np
import matgraph as mg
from matgraph.batch import engine
from multiprocessing import forkserver

if __name__ == "__main__":
    if sys.argv[1] == "thread":  # a Python thread of the caller's
        threading.Thread(target=time.sleep, args=(30,), daemon=True).start()
    elif sys.argv[1] == "pool":  # matgraph's thread pool has run work
        mg.run_node("blur", {"image": np.random.rand(256, 256, 3).astype(np.float32)}, {}, threads=2)
    engine._start_worker_server_early()
    p = multiprocessing.get_context("forkserver").Process(target=engine.find_default_flow)
    p.start()
    p.join(60)
    pid = forkserver._forkserver._forkserver_pid
    cmdline = open(f"/proc/{pid}/cmdline", "rb").read()
    print(pid, "spawned" if b"multiprocessing.forkserver" in cmdline else "forked", p.exitcode)
"""


@pytest.mark.parametrize("before,how", [("nothing", "forked"), ("thread", "spawned"), ("pool", "spawned")])
def test_worker_server_is_forked_only_when_safe_and_goes_with_the_batch(tmp_path, before, how):
    probe = tmp_path / "probe.py"
    probe.write_text(SERVER_PROBE)
    r = subprocess.run([sys.executable, str(probe), before], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    pid, made, exitcode = r.stdout.split()
    assert made == how and exitcode == "0", r.stdout  # and the server forks working processes either way
    # The server leaves with the process that started it (it may linger as a zombie of init's).
    deadline = time.time() + 10
    while time.time() < deadline:
        try:
            state = pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            break
        if state == "Z":
            break
        time.sleep(0.05)
    else:
        pytest.fail(f"the worker server {pid} outlived its batch")
