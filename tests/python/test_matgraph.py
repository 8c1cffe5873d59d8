"""pytest tests of the matgraph Python module: graphs, parameters, numpy images, errors, GIL release."""
import json
import os
import threading

import numpy as np
import pytest

import matgraph


def test_nodes_are_declared():
    names = {n["type"] for n in matgraph.nodes()}
    for expected in ("load_image", "save_image", "sobel_normal", "grayscale_to_height", "material_assemble"):
        assert expected in names
    sobel = next(n for n in matgraph.nodes() if n["type"] == "sobel_normal")
    assert any(p["name"] == "depth" for p in sobel["params"])
    assert sobel["doc"]


def test_run_node_on_numpy_tilted_plane_is_exact():
    w = h = 32
    slope = 0.01  # height units per texel along u
    xs = np.arange(w, dtype=np.float32)
    height = np.tile(0.3 + slope * xs, (h, 1))[:, :, None]
    out = matgraph.run_node("sobel_normal", {"height": height}, {"depth": 0.5, "border": "clamp"})
    n = out["normal"]
    assert n.shape == (h, w, 3)
    expected = np.array([-0.5 * slope * w, 0.0, 1.0])
    expected /= np.linalg.norm(expected)
    interior = n[2:-2, 2:-2].reshape(-1, 3)
    assert np.allclose(interior, expected, atol=1e-5)


def test_run_node_errors_are_matgraph_errors():
    with pytest.raises(matgraph.Error, match="unknown node type 'nope'"):
        matgraph.run_node("nope")
    with pytest.raises(matgraph.Error, match="has no parameter 'bogus'"):
        matgraph.run_node("sobel_normal", {"height": np.zeros((4, 4, 1), np.float32)}, {"bogus": 1})
    with pytest.raises(matgraph.Error, match="height"):
        matgraph.run_node("sobel_normal", {"height": np.zeros((4, 4, 3), np.float32)})


def _graph(tmp_path, image_file):
    text = json.dumps({
        "matgraph_graph": 1,
        "nodes": {
            "src": {"type": "load_image", "params": {"file": image_file, "kind": "data"}},
            "normal": {"type": "sobel_normal", "inputs": {"height": "src.image"}, "params": {"depth": 0.02}},
        },
        "outputs": {"normal": "normal.normal", "height": "src.image"},
    })
    return matgraph.Graph.from_json(text, str(tmp_path))


def test_graph_evaluate_set_and_incremental(tmp_path):
    rng = np.random.default_rng(3)
    height = rng.random((24, 20, 1)).astype(np.float32)
    matgraph.run_node("save_image", {"image": height}, {"file": str(tmp_path / "h.exr"), "kind": "data", "bits": "float"})
    g = _graph(tmp_path, "h.exr")  # relative to the graph's folder
    out = g.evaluate()
    assert np.allclose(out["height"], height, atol=1e-6)
    assert out["normal"].shape == (24, 20, 3)
    assert g.report["kernel_calls"] == 2
    g.set("normal.depth", 0.2)
    out2 = g.evaluate()
    assert g.report["kernel_calls"] == 1  # only the node whose parameter changed
    assert not np.allclose(out2["normal"], out["normal"])
    with pytest.raises(matgraph.Error, match="no parameter 'nosuch'"):
        g.set("normal.nosuch", 1.0)
    with pytest.raises(matgraph.Error, match="out of range"):
        g.set("normal.depth", -5.0)


def test_graph_errors_name_the_file(tmp_path):
    g = _graph(tmp_path, "missing.png")
    with pytest.raises(matgraph.Error, match="missing.png"):
        g.evaluate()
    with pytest.raises(matgraph.Error, match="malformed JSON"):
        matgraph.Graph.from_json("{", ".")


def test_gil_is_released_while_nodes_run(tmp_path):
    big = np.random.default_rng(1).random((1024, 1024, 1)).astype(np.float32)
    done = threading.Event()

    def work():
        for _ in range(4):
            matgraph.run_node("blur", {"image": big}, {"sigma": 12.0})
        done.set()

    t = threading.Thread(target=work)
    t.start()
    spins = 0
    while not done.is_set():
        spins += 1
    t.join()
    # With the GIL held by C++ the main thread would barely run while the blurs execute.
    assert spins > 20000


def test_plugin_loads(tmp_path):
    plugin_dir = os.environ.get("MATGRAPH_TEST_PLUGIN_DIR")
    if not plugin_dir:
        pytest.fail("MATGRAPH_TEST_PLUGIN_DIR is not set (ctest sets it)")
    matgraph.load_plugins(plugin_dir)
    assert "plugin_scale" in {n["type"] for n in matgraph.nodes()}
    assert matgraph.run_node("plugin_scale", {"value": 1.5}, {"factor": 3.0})["value"] == pytest.approx(4.5)
