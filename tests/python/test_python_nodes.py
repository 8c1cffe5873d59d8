"""Nodes defined in Python with @matgraph.node: declaration, evaluation inside graphs, errors, the GIL."""
import json
import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import matgraph as mg


@mg.node("py_gain", inputs={"image": ("image", "the image")}, params={"gain": (1.0, 0.0, 10.0, "multiplier")},
         outputs={"image": ("image", "image times gain")}, doc="multiplies an image")
def py_gain(image, gain):
    return {"image": image * np.float32(gain)}


@mg.node("py_fail", inputs={"image": "image"}, outputs={"image": "image"})
def py_fail(image):
    raise ValueError("this node always fails")


@mg.node("py_stats", inputs={"image": "image", "mask": ("image", "optional mask", True)},
         params={"mode": ("mean", ["mean", "max"], "statistic")}, outputs={"value": "float"})
def py_stats(image, mask, mode):
    if mask is not None:
        image = image * mask
    return float(image.mean() if mode == "mean" else image.max())


@mg.node("py_sleep", inputs={"image": "image"}, params={"seconds": (0.2, 0.0, 10.0, "sleep")},
         outputs={"image": "image"})
def py_sleep(image, seconds):
    time.sleep(seconds)  # releases the GIL, as numpy-heavy kernels do
    return image


def test_declaration_is_in_the_registry():
    info = mg.nodes()["py_gain"]
    assert info.python and info.category == "python" and info.doc == "multiplies an image"
    p = info.params["gain"]
    assert (p.type, p.default, p.min, p.max, p.doc) == ("float", 1.0, 0.0, 10.0, "multiplier")
    assert info.inputs["image"].doc == "the image"
    assert mg.nodes()["py_stats"].params["mode"].choices == ("mean", "max")
    assert mg.nodes()["py_stats"].inputs["mask"].optional


def test_python_node_in_a_graph(rng):
    a = rng.random((8, 8, 3)).astype(np.float32)
    g = mg.Graph()
    src = g.add_array("src", a)
    n = g.add("py_gain", "gain", image=src.image, gain=3.0)
    s = g.add("py_stats", "stats", image=n.image)
    out = g.evaluate([n.image, s.value])
    assert np.allclose(out["gain.image"], a * 3.0)
    assert out["stats.value"] == pytest.approx(float((a * 3).mean()), rel=1e-5)
    n["gain"] = 2.0
    assert np.allclose(g.evaluate([n.image])["gain.image"], a * 2.0)


def test_python_node_between_cpp_nodes(rng):
    g = mg.Graph()
    src = g.add_array("src", rng.random((16, 16)).astype(np.float32))
    gain = g.add("py_gain", "gain", image=src.image, gain=0.5)
    n = g.add("sobel_normal", "normal", height=gain.image, depth=0.1)
    out = g.evaluate([n.normal])["normal.normal"]
    assert out.shape == (16, 16, 3) and np.isfinite(out).all()


def test_python_node_parameter_range_is_enforced(rng):
    g = mg.Graph()
    with pytest.raises(mg.ParameterError, match="out of range"):
        g.add("py_gain", "gain", gain=50.0)


def test_run_node_on_a_python_node(rng):
    a = rng.random((4, 4, 1)).astype(np.float32)
    out = mg.run_node("py_stats", {"image": a}, {"mode": "max"})
    assert out["value"] == pytest.approx(float(a.max()))


def test_exception_becomes_the_node_error_with_traceback(rng):
    g = mg.Graph()
    src = g.add_array("src", rng.random((4, 4, 1)).astype(np.float32))
    g.add("py_fail", "broken", image=src.image)
    with pytest.raises(mg.NodeError) as e:
        g.evaluate(["broken.image"])
    msg = str(e.value)
    assert e.value.node == "broken"
    assert "ValueError: this node always fails" in msg and "Traceback" in msg and "py_fail" in msg


def test_wrong_return_value_is_a_node_error(rng):
    @mg.node("py_bad_return", inputs={"image": "image"}, outputs={"image": "image", "other": "image"})
    def bad(image):
        return {"image": image}
    with pytest.raises(mg.NodeError, match="output 'other'"):
        mg.run_node("py_bad_return", {"image": rng.random((2, 2)).astype(np.float32)})

    @mg.node("py_nan", inputs={"image": "image"}, outputs={"image": "image"})
    def nan(image):
        return image * np.float32("nan")
    with pytest.raises(mg.NodeError, match="NaN"):
        mg.run_node("py_nan", {"image": rng.random((2, 2)).astype(np.float32)})


def test_redeclaring_rebinds_or_refuses():
    @mg.node("py_twice", params={"k": (1, 0, 10, "k")}, outputs={"value": "float"})
    def first(k):
        return 1.0

    @mg.node("py_twice", params={"k": (1, 0, 10, "k")}, outputs={"value": "float"})
    def second(k):
        return 2.0
    assert mg.run_node("py_twice")["value"] == 2.0
    with pytest.raises(mg.GraphError, match="already registered"):
        mg.node("py_twice", outputs={"other": "float"})(second)
    with pytest.raises(mg.GraphError, match="already a C\\+\\+ node"):
        mg.node("sobel_normal", outputs={"x": "float"})(second)
    with pytest.raises(mg.GraphError, match="unknown port type"):
        mg.node("py_badtype", outputs={"x": "tensor"})(second)


_meeting = threading.Barrier(2, timeout=20)


@mg.node("py_meet", inputs={"image": "image"}, params={"tag": (0, 0, 10, "distinguishes the two")},
         outputs={"image": "image"})
def py_meet(image, tag):
    _meeting.wait()  # returns only when the other branch's Python node runs at the same time
    return image


def test_other_nodes_run_while_a_python_node_waits(rng):
    # Two Python nodes in parallel branches meet at a barrier: were they run one after the other (the GIL
    # held across a kernel, or the branches serialised), the first would wait in vain and the barrier break.
    # No clock is involved, so a loaded machine cannot fail it.
    _meeting.reset()
    g = mg.Graph()
    src = g.add_array("src", rng.random((4, 4)).astype(np.float32))
    a = g.add("py_meet", "a", image=src.image, tag=1)
    b = g.add("py_meet", "b", image=src.image, tag=2)
    out = g.evaluate([a.image, b.image], threads=2)
    assert len(out) == 2 and not _meeting.broken


_ran_on = []


@mg.node("py_where", inputs={"image": "image"}, outputs={"image": "image"})
def py_where(image):
    _ran_on.append(threading.get_ident())
    return image


def _thread_that_ran_py_where(rng, **kwargs):
    g = mg.Graph()  # a fresh graph each time: nothing cached
    n = g.add("py_where", "where", image=g.add_array("src", rng.random((4, 4)).astype(np.float32)).image)
    _ran_on.clear()
    g.evaluate([n.image], threads=1, **kwargs)
    return _ran_on[0]


def test_a_call_with_nothing_to_poll_runs_inline_off_the_main_thread(rng):
    # Off the main thread, with no progress callback and no cancel token, nothing needs polling (Python
    # delivers Ctrl-C to the main thread only): the work runs inline, on the caller's thread, without a
    # helper thread whose 20 ms wake-ups preempt the busy cores of a Dask worker's item.
    seen = {}

    def in_a_thread():
        me = threading.get_ident()
        seen["inline"] = _thread_that_ran_py_where(rng) == me
        seen["with progress"] = _thread_that_ran_py_where(rng, progress=lambda *a: None) == me
        seen["with a token"] = _thread_that_ran_py_where(rng, cancel=threading.Event()) == me
        g = mg.Graph()
        g.add("py_fail", "fail", image=g.add_array("src", rng.random((4, 4)).astype(np.float32)).image)
        try:
            g.evaluate(["fail.image"], threads=1)
        except mg.NodeError as e:
            seen["error"] = str(e)

    t = threading.Thread(target=in_a_thread)
    t.start()
    t.join(30)
    assert seen == {"inline": True, "with progress": False, "with a token": False, "error": seen.get("error")}
    assert "this node always fails" in seen["error"]
    # On the main thread the call is polled for Ctrl-C, so it runs on a helper thread.
    assert _thread_that_ran_py_where(rng) != threading.get_ident()


def test_saved_graph_names_its_python_nodes_and_the_cli_refuses_clearly(tmp_path, rng):
    img = rng.random((8, 8, 1)).astype(np.float32)
    mg.run_node("save_image", {"image": img}, {"file": str(tmp_path / "h.exr"), "kind": "data", "bits": "float"})
    g = mg.Graph()
    src = g.add("load_image", "src", file=str(tmp_path / "h.exr"), kind="data")
    n = g.add("py_gain", "gain", image=src.image, gain=2.0)
    g.set_output("out", n.image)
    g.save(tmp_path / "g.json")
    doc = json.loads((tmp_path / "g.json").read_text())
    assert doc["python_nodes"] == {"py_gain": __name__}
    env = dict(os.environ)
    env.pop("MATGRAPH_PYTHON_NODES", None)
    r = subprocess.run([sys.executable, "-m", "matgraph", "run", str(tmp_path / "g.json")], env=env,
                       capture_output=True, text=True)
    assert r.returncode == 1
    assert "py_gain" in r.stderr and "Python node" in r.stderr and "MATGRAPH_PYTHON_NODES" in r.stderr


def test_python_nodes_module_runs_from_python_m_matgraph(tmp_path, rng):
    (tmp_path / "my_nodes.py").write_text(
        "import matgraph as mg\n"
        "@mg.node('py_halve', inputs={'image': 'image'}, outputs={'image': 'image'})\n"
        "def halve(image):\n    return image * 0.5\n")
    img = rng.random((8, 8, 1)).astype(np.float32)
    mg.run_node("save_image", {"image": img}, {"file": str(tmp_path / "h.exr"), "kind": "data", "bits": "float"})
    graph = {"matgraph_graph": 1, "python_nodes": {"py_halve": "my_nodes"},
             "nodes": {"src": {"type": "load_image", "params": {"file": "h.exr", "kind": "data"}},
                       "half": {"type": "py_halve", "inputs": {"image": "src.image"}}},
             "outputs": {"half": "half.image"}}
    (tmp_path / "g.json").write_text(json.dumps(graph))
    env = dict(os.environ, MATGRAPH_PYTHON_NODES="my_nodes",
               PYTHONPATH=str(tmp_path) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run([sys.executable, "-m", "matgraph", "run", str(tmp_path / "g.json"), "-o",
                        str(tmp_path / "out")], env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    back = mg.run_node("load_image", {}, {"file": str(tmp_path / "out" / "half.exr"), "kind": "data"})["image"]
    assert np.allclose(back[..., 0], img[..., 0] * 0.5, atol=1e-6)
