"""matgraph.Material: built from arrays, maps by name, tilt, load/save round trips, validation."""
import numpy as np
import pytest

import matgraph as mg
from conftest import lobe


def test_material_from_arrays(rng):
    d = rng.random((8, 10, 3)).astype(np.float32)
    idx = np.stack([np.full((8, 10), 0.25), np.full((8, 10), 0.75)], axis=2).astype(np.float32)
    m = mg.Material(diffuse=d, height=np.full((8, 10), 0.5, np.float32), specular=[lobe(), lobe(intensity=2.0)],
                    index=idx, depth=0.05)
    assert np.array_equal(m.diffuse, d)
    assert m.height.shape == (8, 10, 1)
    assert len(m.specular) == 2 and m.index.shape == (8, 10, 2)
    assert m.depth == pytest.approx(0.05)
    assert m.validate() == []


def test_defaults_are_constants():
    m = mg.Material()
    assert m.height == [0.5] and m.fresnel == pytest.approx([0.04])
    assert "no specular" in " ".join(m.validate()).lower() or m.validate()


def test_maps_mapping(rng, material):
    d = rng.random((24, 32, 3)).astype(np.float32)
    material.maps["diffuse"] = d
    assert np.array_equal(material.maps["diffuse"], d)
    material.maps["specular_1"] = lobe(intensity=0.5)
    assert len(material.specular) == 2
    assert "specular_1" in material.maps and "height" in material.maps
    with pytest.raises(KeyError):
        material.maps["glitter"] = d
    del material.maps["specular_1"]
    assert len(material.specular) == 1


def test_uint8_map_is_scaled(material):
    material.maps["specular_mask"] = np.full((24, 32), 255, np.uint8)
    assert material.specular_mask.max() == pytest.approx(1.0)


def test_tilt_curve(material):
    assert material.tilt == [(0.0, 0.0), (1.0, 1.0)]
    material.tilt = [(0.0, 0.0), (0.5, 0.7), (1.0, 1.0)]
    assert material.tilt[1] == pytest.approx((0.5, 0.7))
    material.tilt = {"points": [(0, 0), (1, 1)], "interpolation": "linear"}
    assert material.tilt_linear
    with pytest.raises(mg.ParameterError, match="increase"):
        material.tilt = [(0.5, 0.0), (0.2, 1.0)]
    with pytest.raises(mg.ParameterError, match="two points"):
        material.tilt = [(0.5, 0.5)]


def test_save_and_load_round_trip(tmp_path, material):
    material.tilt = [(0.0, 0.0), (0.4, 0.6), (1.0, 1.0)]
    material.save(tmp_path / "m.material")
    m2 = mg.Material.load(tmp_path / "m.material")
    assert np.allclose(m2.diffuse, material.diffuse, atol=2e-5)
    assert np.allclose(m2.height, material.height, atol=2e-5)
    assert m2.tilt[1] == pytest.approx((0.4, 0.6))
    assert m2.depth == pytest.approx(material.depth)


def test_invalid_material_is_refused_on_save(tmp_path, material, rng):
    material.maps["height"] = rng.random((5, 5)).astype(np.float32)  # size differs from diffuse
    with pytest.raises(mg.ValidationError) as e:
        material.save(tmp_path / "m.material")
    assert e.value.messages and any("height" in m for m in e.value.messages)


def test_nan_map_is_invalid(material):
    bad = np.full((24, 32), np.nan, np.float32)
    material.maps["height"] = bad
    assert any("nan" in p.lower() or "finite" in p.lower() for p in material.validate())


def test_bad_keyword_and_bad_map():
    with pytest.raises(TypeError, match="unknown keyword 'glitter'"):
        mg.Material(glitter=1.0)
    with pytest.raises(TypeError, match="specular"):
        mg.Material(specular=np.zeros((4, 4, 3), np.float32))
    with pytest.raises(TypeError, match="diffuse"):
        mg.Material(diffuse="red")


def test_material_flows_through_run_node(material):
    split = mg.run_node("material_split", {"material": material})
    assert np.allclose(split["diffuse"], material.diffuse, atol=1e-6)
    out = mg.run_node("material_assemble", {"diffuse": split["diffuse"], "height": split["height"]},
                      {"depth": 0.03})["material"]
    assert isinstance(out, mg.Material) and out.depth == pytest.approx(0.03)
