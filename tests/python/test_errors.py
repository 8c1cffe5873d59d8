"""The exception hierarchy: every failure is a matgraph.Error subclass, never a bare RuntimeError."""
import numpy as np
import pytest

import matgraph as mg


def test_hierarchy():
    assert issubclass(mg.GraphError, mg.Error)
    assert issubclass(mg.ParameterError, mg.GraphError) and issubclass(mg.ParameterError, ValueError)
    assert issubclass(mg.ValidationError, mg.Error)
    assert issubclass(mg.NodeError, mg.Error)
    assert issubclass(mg.IOError, mg.Error) and issubclass(mg.IOError, OSError)
    assert issubclass(mg.NodeIOError, mg.NodeError) and issubclass(mg.NodeIOError, mg.IOError)
    assert issubclass(mg.ArrayTypeError, TypeError)
    assert not issubclass(mg.Error, RuntimeError)


def test_validation_error_lists_every_message(tmp_path):
    g = mg.Graph()
    g.add("sobel_normal", "a")          # missing input
    g.add("grayscale_to_height", "b")  # missing input
    with pytest.raises(mg.ValidationError) as e:
        g.evaluate(["a.normal", "b.height"])
    msgs = e.value.messages
    assert len(msgs) >= 2
    assert any("'a'" in m for m in msgs) and any("'b'" in m for m in msgs)
    assert all(m in str(e.value) for m in msgs)


def test_node_error_names_node_and_port():
    with pytest.raises(mg.NodeError) as e:
        mg.run_node("sobel_normal", {"height": np.zeros((4, 4, 3), np.float32)})
    assert e.value.node == "sobel_normal"
    assert e.value.port == "height"


def test_node_error_from_a_graph_names_the_node(tmp_path):
    g = mg.Graph()
    bad = g.add_array("rgb", np.zeros((4, 4, 3), np.float32))
    g.add("sobel_normal", "normal", height=bad.image)
    with pytest.raises(mg.NodeError) as e:
        g.evaluate(["normal.normal"])
    assert e.value.node == "normal" and e.value.port == "height"
    assert "node 'normal' (sobel_normal)" in str(e.value)


def test_missing_file_in_a_node_is_a_node_io_error(tmp_path):
    g = mg.Graph()
    g.add("load_image", "photo", file=str(tmp_path / "missing.png"))
    with pytest.raises(mg.NodeIOError, match="missing.png") as e:
        g.evaluate(["photo.image"])
    assert isinstance(e.value, OSError) and e.value.node == "photo"


def test_unknown_node_type_in_run_node():
    with pytest.raises(mg.GraphError, match="unknown node type 'nope'"):
        mg.run_node("nope")


def test_run_node_bad_names():
    with pytest.raises(mg.GraphError, match="no input 'nosuch'"):
        mg.run_node("levels", {"nosuch": np.zeros((2, 2), np.float32)})
    with pytest.raises(mg.GraphError, match="missing required input 'image'"):
        mg.run_node("levels")
    with pytest.raises(mg.ParameterError, match="no parameter 'bogus'"):
        mg.run_node("levels", {"image": np.zeros((2, 2), np.float32)}, {"bogus": 1})
    with pytest.raises(mg.ParameterError, match="out of range"):
        mg.run_node("levels", {"image": np.zeros((2, 2), np.float32)}, {"gamma": 100.0})
    with pytest.raises(TypeError, match="parameter 'gamma'"):
        mg.run_node("levels", {"image": np.zeros((2, 2), np.float32)}, {"gamma": object()})


def test_material_load_error_is_io_error(tmp_path):
    with pytest.raises(mg.IOError, match="nowhere"):
        mg.Material.load(tmp_path / "nowhere.material")


def test_a_folder_given_as_a_file_is_an_io_error(tmp_path):
    with pytest.raises(mg.IOError, match="is a folder"):
        mg.Graph.load(tmp_path)
    (tmp_path / "scene.json").mkdir()
    with pytest.raises(mg.IOError, match="scene.json"):
        mg.render(tmp_path / "scene.json")


def test_no_bare_runtime_errors_from_the_extension(tmp_path):
    calls = [
        lambda: mg.Graph.load(tmp_path / "x.json"),
        lambda: mg.Graph.from_json("{", "."),
        lambda: mg.run_node("nope"),
        lambda: mg.Material.load(tmp_path),
        lambda: mg.Material(bogus=1),
        lambda: mg.render(tmp_path / "scene.json"),
        lambda: mg.load_plugins(str(tmp_path / "no_plugins_here")),
    ]
    for call in calls:
        try:
            call()
        except mg.Error:
            pass
        else:
            raise AssertionError("expected a matgraph.Error")
