"""Graph core v2 through Python: connected parameters, list inputs, sub-graphs as node types, the C++
editor's undo/redo, refused edits."""
import json

import numpy as np
import pytest

import matgraph as mg

from conftest import lobe


def two_normals(rng):
    g = mg.Graph()
    src = g.add_array("px", rng.random((16, 12)).astype(np.float32))
    d = g.add("value.float", "d", value=0.05)
    a = g.add("sobel_normal", "a", height=src.image, depth=d.value)
    b = g.add("sobel_normal", "b", height=src.image)
    b.depth = d.value
    return g, src, d, a, b


def test_a_parameter_connected_to_a_value_node_drives_two_nodes(rng):
    g, src, d, a, b = two_normals(rng)
    assert a.inputs["depth"] == "d.value" and b.depth == d.value and "depth" not in b.params
    px = g.evaluate(src.image)["px.image"]
    for depth in (0.05, 0.4):
        d.value = depth
        out = g.evaluate([a.normal, b.normal])
        want = mg.run_node("sobel_normal", {"height": px}, {"depth": depth})["normal"]
        assert np.allclose(out["a.normal"], want, atol=1e-6) and np.allclose(out["b.normal"], want, atol=1e-6)
    assert {n["id"] for n in g.report["nodes"] if not n["cache_hit"]} >= {"d", "a", "b"}
    assert g.downstream(d) == ["a", "b"]


def test_a_value_replaces_a_parameter_connection(rng):
    g, src, d, a, b = two_normals(rng)
    a.depth = 0.3
    assert "depth" not in a.inputs and a.depth == pytest.approx(0.3)
    g.undo()
    assert a.inputs["depth"] == "d.value"  # the value and the disconnection were one step


def test_a_connected_parameter_is_checked_on_arrival(rng):
    g, src, d, a, b = two_normals(rng)
    d.value = -3.0  # fine for value.float, out of range for sobel_normal.depth
    with pytest.raises(mg.NodeError, match="depth"):
        g.evaluate(a.normal)


def test_list_input_of_two_arrays(rng):
    diffuse = rng.random((8, 8, 3)).astype(np.float32)
    index = np.stack([np.ones((8, 8)), np.zeros((8, 8))], axis=2).astype(np.float32)
    m = mg.run_node("material_assemble", {"diffuse": diffuse, "index": index,
                                          "specular": [lobe(intensity=1.0), lobe(intensity=0.5)]})["material"]
    assert len(m.specular) == 2
    assert np.asarray(m.specular[0]).max() > np.asarray(m.specular[1]).max() > 0  # in the order given

    g = mg.Graph()
    asm = g.add("material_assemble", "m", diffuse=diffuse, index=index, specular=[lobe(), lobe(intensity=0.5)])
    assert asm.inputs["specular"] == ["m_specular_0.image", "m_specular_1.image"]
    assert len(g.evaluate(asm.material)["m.material"].specular) == 2
    extra = g.add("specular_lobe", "extra", shape="dot", width=20.0, size=32)
    g.connect(extra.map, asm, "specular")  # appends
    assert asm.inputs["specular"][-1] == "extra.map" and len(asm.specular) == 3
    asm.specular = [extra.map]  # assignment sets the whole list
    assert asm.inputs["specular"] == ["extra.map"]
    g.undo()
    assert len(asm.inputs["specular"]) == 3
    with pytest.raises(mg.ArrayTypeError, match="list input"):
        mg.run_node("material_assemble", {"diffuse": diffuse, "specular": lobe()})


def write_subgraph(folder):
    sub = {"matgraph_graph": 1,
           "interface": {"doc": "blur then invert",
                         "inputs": {"image": {"type": "image", "doc": "in"}},
                         "params": {"sigma": {"type": "float", "default": 2.0, "min": 0, "max": 100, "doc": "blur"}},
                         "outputs": {"image": "inv.image"}},
           "nodes": {"b": {"type": "blur", "inputs": {"image": "@image", "sigma": "@sigma"}},
                     "inv": {"type": "invert", "inputs": {"image": "b.image"}}}}
    (folder / "soft_invert.json").write_text(json.dumps(sub))
    return folder / "soft_invert.json"


def test_a_subgraph_file_is_a_node_type(tmp_path, rng):
    path = write_subgraph(tmp_path)
    img = rng.random((12, 10, 1)).astype(np.float32)
    g = mg.Graph()
    s = g.add("graph:" + str(path), "s", image=img, sigma=3.0)
    assert s.info.params["sigma"].default == pytest.approx(2.0) and s.sigma == pytest.approx(3.0)
    out = g.evaluate(s.image)["s.image"]
    blurred = mg.run_node("blur", {"image": img}, {"sigma": 3.0})["image"]
    want = mg.run_node("invert", {"image": blurred})["image"]
    assert np.allclose(out, want, atol=1e-6)
    assert {"s/b", "s/inv"} <= {n["id"] for n in g.report["nodes"]}
    s.sigma = 0.5
    assert not np.allclose(g.evaluate(s.image)["s.image"], out)

    # a graph file using it by a relative path, read back and evaluated from Python
    mg.run_node("save_image", {"image": img}, {"file": str(tmp_path / "in.exr"), "kind": "data", "bits": "float"})
    text = json.dumps({"matgraph_graph": 1,
                       "nodes": {"src": {"type": "load_image", "params": {"file": "in.exr", "kind": "data"}},
                                 "s": {"type": "graph:soft_invert.json", "inputs": {"image": "src.image"},
                                       "params": {"sigma": 3.0}}},
                       "outputs": {"out": "s.image"}})
    g2 = mg.Graph.from_json(text, tmp_path)
    assert g2.validate() == []
    assert np.allclose(g2.evaluate()["s.image"], want, atol=1e-5)


def test_undo_and_redo_go_through_the_editor(rng):
    g, src, d, a, b = two_normals(rng)
    steps = 0
    while g.can_undo:
        g.undo()
        steps += 1
    assert steps == 5 and len(g) == 0  # one step per add (its values and connections included) and b.depth
    for _ in range(steps):
        g.redo()
    assert b.inputs == {"height": "px.image", "depth": "d.value"}
    changed = g.undo()
    assert "b" in changed and "depth" not in b.inputs
    g.redo()
    assert b.depth == d.value


def test_refused_edits_raise_and_change_nothing(rng):
    g, src, d, a, b = two_normals(rng)
    c = g.add("grayscale_to_height", "c", image=a.normal)
    state = ({n.id: n.inputs for n in g}, {n.id: n.params for n in g})
    with pytest.raises(mg.GraphError, match="cycle"):
        g.connect(c.height, a, "height")
    with pytest.raises(mg.GraphError, match="expects"):
        g.connect("c.height", b, "depth")  # an image on a float parameter
    with pytest.raises(mg.GraphError, match="expects"):
        lobe_node = g.add("tilt_curve", "t")
        g.connect(lobe_node.curve, b, "height")
    g.remove("t")
    with pytest.raises(mg.ParameterError, match="out of range"):
        g.add("sobel_normal", "x", height=src.image, depth=-1.0)
    assert "x" not in g  # the add with its connection did not land
    with pytest.raises(mg.GraphError):
        g.add("sobel_normal", "y", height=c.height, depth="not.a.port")
    assert "y" not in g
    assert ({n.id: n.inputs for n in g}, {n.id: n.params for n in g}) == state
    assert b.inputs["depth"] == "d.value" and a.inputs["height"] == "px.image"


@mg.node("py_sum_list", inputs={"images": ("image", "summed", True, True)}, outputs={"image": "image"},
         params={"gain": (1.0, 0.0, 10.0, "multiplier")})
def py_sum_list(images, gain):
    return sum(images) * gain


def test_a_python_node_with_a_list_input_and_a_connected_parameter(rng):
    assert mg.nodes()["py_sum_list"].inputs["images"].list
    a, b = (rng.random((6, 5, 1)).astype(np.float32) for _ in range(2))
    g = mg.Graph()
    k = g.add("value.float", "k", value=2.0)
    s = g.add("py_sum_list", "s", images=[a, b], gain=k.value)
    assert np.allclose(g.evaluate(s.image)["s.image"], (a + b) * 2.0, atol=1e-6)
    k.value = 0.5
    assert np.allclose(g.evaluate(s.image)["s.image"], (a + b) * 0.5, atol=1e-6)
    assert np.allclose(mg.run_node("py_sum_list", {"images": [a, b, a]})["image"], 2 * a + b, atol=1e-6)
