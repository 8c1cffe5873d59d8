"""Graphs built in code: add, connect, set, disconnect, remove, rename, undo/redo, evaluate, save/load."""
import json
import threading

import numpy as np
import pytest

import matgraph as mg


def height_graph(rng, size=(24, 20)):
    g = mg.Graph()
    src = g.add_array("px", rng.random(size + (3,)).astype(np.float32))
    h = g.add("grayscale_to_height", "height", image=src.image, blur=0.7)
    n = g.add("sobel_normal", "normal", height=h.height, depth=0.02)
    return g, src, h, n


def test_add_returns_handles_with_outputs_as_attributes(rng):
    g, src, h, n = height_graph(rng)
    assert isinstance(h.height, mg.Output) and str(h.height) == "height.height"
    assert n.type == "sobel_normal" and n.id == "normal"
    assert n.inputs == {"height": "height.height"}
    assert h.params["blur"] == pytest.approx(0.7)
    assert len(g) == 3 and "normal" in g and g["normal"] == n


def test_evaluate_returns_each_output_once_keyed_node_port(rng):
    g, src, h, n = height_graph(rng)
    out = g.evaluate([n.normal, h.height])
    assert sorted(out) == ["height.height", "normal.normal"]
    assert out["normal.normal"].shape == (24, 20, 3)
    lengths = np.linalg.norm(out["normal.normal"], axis=2)
    assert np.allclose(lengths, 1.0, atol=1e-5)


def test_evaluate_matches_run_node_chain(rng):
    g, src, h, n = height_graph(rng)
    out = g.evaluate(n.normal)["normal.normal"]
    px = g.evaluate(src.image)["px.image"]
    hh = mg.run_node("grayscale_to_height", {"image": px}, {"blur": 0.7})["height"]
    nn = mg.run_node("sobel_normal", {"height": hh}, {"depth": 0.02})["normal"]
    assert np.allclose(out, nn, atol=1e-6)


def test_setting_a_parameter_reruns_only_downstream(rng):
    g, src, h, n = height_graph(rng)
    first = g.evaluate([n.normal])["normal.normal"]
    assert g.report["kernel_calls"] == 2  # the array is held by the graph, not computed
    n["depth"] = 0.2
    second = g.evaluate([n.normal])["normal.normal"]
    assert g.report["kernel_calls"] == 1
    assert not np.allclose(first, second)
    n.depth = 0.02  # attribute spelling, back to the first value: a cache hit
    assert np.array_equal(g.evaluate([n.normal])["normal.normal"], first)
    assert n.depth == pytest.approx(0.02) and n["depth"] == pytest.approx(0.02)


def test_reset_parameter_to_default(rng):
    g, src, h, n = height_graph(rng)
    del n["depth"]
    assert "depth" not in n.params
    assert n["depth"] == pytest.approx(mg.nodes()["sobel_normal"].params["depth"].default)


def test_disconnect_then_validation_lists_the_missing_input(rng):
    g, src, h, n = height_graph(rng)
    g.disconnect(n, "height")
    problems = g.validate()
    assert any("normal" in p and "height" in p for p in problems)
    with pytest.raises(mg.ValidationError) as e:
        g.evaluate([n.normal])
    assert e.value.messages == problems


def test_assigning_none_disconnects_and_assigning_an_output_connects(rng):
    g, src, h, n = height_graph(rng)
    n.height = None
    assert n.inputs == {}
    n.height = h.height
    assert n.inputs == {"height": "height.height"}


def test_assigning_an_array_to_an_input_feeds_it(rng):
    g = mg.Graph()
    n = g.add("sobel_normal", "n", height=rng.random((8, 8)).astype(np.float32))
    assert n.inputs["height"] == "n_height.image"
    assert g.evaluate([n.normal])["n.normal"].shape == (8, 8, 3)


def test_remove_drops_connections_and_outputs(rng):
    g, src, h, n = height_graph(rng)
    g.set_output("h", h.height)
    g.remove(h)
    assert "height" not in g
    assert n.inputs == {}
    assert g.outputs == {}


def test_rename_keeps_connections(rng):
    g, src, h, n = height_graph(rng)
    g.set_output("h", h.height)
    h2 = g.rename(h, "relief")
    assert h2.id == "relief" and "height" not in g
    assert n.inputs == {"height": "relief.height"}
    assert g.outputs == {"h": "relief.height"}
    assert "normal.normal" in g.evaluate([n.normal])


def test_undo_and_redo(rng):
    g, src, h, n = height_graph(rng)
    n["depth"] = 0.3
    g.remove(h)
    assert "height" not in g
    g.undo()
    assert "height" in g and n.inputs == {"height": "height.height"}
    g.undo()
    assert n["depth"] == pytest.approx(0.02)
    g.redo()
    assert n["depth"] == pytest.approx(0.3)
    assert g.can_undo and g.can_redo
    g.redo()
    assert not g.can_redo
    with pytest.raises(mg.GraphError, match="nothing to redo"):
        g.redo()


def test_undo_on_an_empty_graph_is_an_error():
    with pytest.raises(mg.GraphError, match="nothing to undo"):
        mg.Graph().undo()


def test_ids_are_made_up_when_missing():
    g = mg.Graph()
    a = g.add("specular_lobe")
    b = g.add("specular_lobe")
    assert a.id != b.id and a.id.startswith("specular_lobe")


def test_bad_edits_raise_graph_errors(rng):
    g, src, h, n = height_graph(rng)
    with pytest.raises(mg.GraphError, match="unknown node type 'nope'"):
        g.add("nope")
    with pytest.raises(mg.GraphError, match="'normal' already exists"):
        g.add("sobel_normal", "normal")
    with pytest.raises(mg.GraphError, match="may not"):
        g.add("sobel_normal", "bad.id")
    with pytest.raises(mg.GraphError, match="no output 'nosuch'"):
        g.connect("height.nosuch", n, "height")
    with pytest.raises(mg.GraphError, match="expects image"):
        lobe = g.add("tilt_curve", "t")
        g.connect(lobe.curve, n, "height")
    with pytest.raises(mg.GraphError, match="cycle"):
        g.connect(n.normal, h, "image")
    with pytest.raises(mg.GraphError, match="no node 'ghost'"):
        g.remove("ghost")
    with pytest.raises(AttributeError, match="no output, parameter or input 'bogus'"):
        n.bogus


def test_bad_parameters_raise_parameter_errors(rng):
    g, src, h, n = height_graph(rng)
    with pytest.raises(mg.ParameterError, match="no input or parameter 'nosuch'"):
        n["nosuch"] = 1.0
    with pytest.raises(mg.ParameterError, match="out of range") as e:
        n["depth"] = -5.0
    assert isinstance(e.value, ValueError) and isinstance(e.value, mg.GraphError)
    with pytest.raises(mg.ParameterError, match="finite"):
        n["depth"] = float("nan")
    with pytest.raises(mg.Error):
        g.add("sobel_normal", "n2", depth="deep")


def test_save_and_load_round_trip(tmp_path, rng):
    img = rng.random((16, 12, 1)).astype(np.float32)
    mg.run_node("save_image", {"image": img}, {"file": str(tmp_path / "h.exr"), "kind": "data", "bits": "float"})
    g = mg.Graph()
    src = g.add("load_image", "src", file=str(tmp_path / "h.exr"), kind="data")
    n = g.add("sobel_normal", "normal", height=src.image, depth=0.05)
    g.set_output("normal", n.normal)
    g.save(tmp_path / "g.json")
    doc = json.loads((tmp_path / "g.json").read_text())
    assert doc["nodes"]["normal"]["inputs"] == {"height": "src.image"}
    g2 = mg.Graph.load(tmp_path / "g.json")
    assert g2.outputs == {"normal": "normal.normal"}
    assert g2["normal"]["depth"] == pytest.approx(0.05)
    assert np.array_equal(g2.evaluate()["normal.normal"], g.evaluate()["normal.normal"])


def test_graph_with_an_array_cannot_be_saved(tmp_path, rng):
    g, *_ = height_graph(rng)
    with pytest.raises(mg.GraphError, match="holds a numpy array"):
        g.save(tmp_path / "g.json")


def test_load_errors_name_the_file(tmp_path):
    with pytest.raises(mg.IOError, match="missing.json"):
        mg.Graph.load(tmp_path / "missing.json")
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(mg.GraphError, match="bad.json"):
        mg.Graph.load(tmp_path / "bad.json")


def test_default_flow_loads_and_validates(repo):
    g = mg.Graph.load(repo / "samples/graphs/single_photo.json")
    assert g.validate() == []
    assert "material" in g.outputs and g.outputs["normal"] == "height.normal"
    assert g["height"].type == "graph:flow/height.json" and g["depth"].type == "value.float"
    assert g["height"].inputs["depth"] == "depth.value" and g["height"].depth == mg.Output("depth", "value")
    assert g["height"].info.params["method"].default == "bandpass"  # an interface parameter
    assert g["height"].info.params["contrast"].default == pytest.approx(0.0)
    assert g["specular"].info.graph_file.endswith("specular.json")


def test_set_from_string_parses_as_the_command_line_does(repo):
    g = mg.Graph.load(repo / "samples/graphs/single_photo.json")
    g.set_from_string("depth.value=0.05")
    g.set_from_string("photo.kind=data")
    assert g["depth"]["value"] == pytest.approx(0.05) and g["photo"]["kind"] == "data"
    assert g.can_undo  # one step of the history
    with pytest.raises(mg.GraphError, match="no node 'nowhere'"):
        g.set_from_string("nowhere.value=1")
    with pytest.raises(mg.ParameterError, match="no parameter 'bogus'"):
        g.set_from_string("depth.bogus=1")
    with pytest.raises(mg.ParameterError, match="depth"):
        g.set_from_string("depth.value=not-a-number")
    with pytest.raises(mg.ParameterError, match="node.param=value"):
        g.set_from_string("depth")
    assert g["depth"]["value"] == pytest.approx(0.05)  # refused edits change nothing


def test_progress_reports_every_node_on_the_calling_thread(rng):
    g, src, h, n = height_graph(rng)
    seen = []
    g.evaluate([n.normal], progress=lambda done, total, label: seen.append((done, total, label,
                                                                             threading.get_ident())))
    assert [s[0] for s in seen] == [1, 2]  # the held array "px" is no node run
    assert all(s[1] == 2 for s in seen)
    assert {s[2] for s in seen} == {"height", "normal"}
    assert {s[3] for s in seen} == {threading.get_ident()}


def test_cancel_token_set_before_the_call(rng):
    g, src, h, n = height_graph(rng)
    ev = threading.Event()
    ev.set()
    with pytest.raises(mg.CancelledError):
        g.evaluate([n.normal], cancel=ev)
    assert "normal.normal" in g.evaluate([n.normal])  # the graph still works afterwards


def test_cancel_from_the_progress_callback(rng):
    g, src, h, n = height_graph(rng)
    ev = threading.Event()
    with pytest.raises(mg.CancelledError):
        g.evaluate([n.normal], threads=1, progress=lambda d, t, l: ev.set(), cancel=ev)


def test_exception_in_the_progress_callback_propagates(rng):
    g, src, h, n = height_graph(rng)

    def boom(done, total, label):
        raise ZeroDivisionError("from the callback")
    with pytest.raises(ZeroDivisionError, match="from the callback"):
        g.evaluate([n.normal], progress=boom)


def test_bad_cancel_token_is_a_type_error(rng):
    g, src, h, n = height_graph(rng)
    with pytest.raises(TypeError, match="is_set"):
        g.evaluate([n.normal], cancel=object())


def test_gil_is_released_while_nodes_run():
    big = np.random.default_rng(1).random((1024, 1024, 1)).astype(np.float32)
    done = threading.Event()

    def work():
        for _ in range(3):
            mg.run_node("blur", {"image": big}, {"sigma": 12.0})
        done.set()

    t = threading.Thread(target=work)
    t.start()
    spins = 0
    while not done.is_set():
        spins += 1
    t.join()
    assert spins > 20000  # with the GIL held by C++ the main thread would barely run
