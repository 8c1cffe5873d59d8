"""Array conventions: dtypes, shapes, layouts, zero copy, and the TypeErrors for everything else."""
import numpy as np
import pytest

import matgraph as mg


def passthrough(arr):
    """Feeds `arr` through a graph input and back out unchanged."""
    g = mg.Graph()
    src = g.add_array("src", arr)
    return g.evaluate([src.image])["src.image"]


def test_float32_is_linear_and_comes_back_hwc(rng):
    a = rng.random((5, 7, 3)).astype(np.float32)
    out = passthrough(a)
    assert out.dtype == np.float32 and out.shape == (5, 7, 3)
    assert np.array_equal(out, a)


def test_float64_is_converted_to_float32(rng):
    a = rng.random((4, 6, 2))
    out = passthrough(a)
    assert out.dtype == np.float32
    assert np.allclose(out, a, atol=1e-7)


def test_uint8_is_scaled_to_unit_range():
    a = np.array([[0, 51, 255]], dtype=np.uint8)
    out = passthrough(a)
    assert out.shape == (1, 3, 1)
    assert np.allclose(out[0, :, 0], [0.0, 0.2, 1.0], atol=1e-7)


def test_uint16_is_scaled_to_unit_range():
    a = np.array([[0, 65535], [13107, 32768]], dtype=np.uint16)
    out = passthrough(a)
    assert np.allclose(out[..., 0], a / 65535.0, atol=1e-7)


def test_two_dimensional_is_one_channel(rng):
    a = rng.random((8, 9)).astype(np.float32)
    out = passthrough(a)
    assert out.shape == (8, 9, 1)
    assert np.array_equal(out[..., 0], a)


def test_fortran_ordered_array(rng):
    a = np.asfortranarray(rng.random((6, 5, 3)).astype(np.float32))
    assert not a.flags.c_contiguous
    assert np.array_equal(passthrough(a), a)


def test_non_contiguous_slices(rng):
    base = rng.random((20, 30, 4)).astype(np.float32)
    a = base[::2, 3:25:3, 1:4]
    assert not a.flags.c_contiguous
    assert np.array_equal(passthrough(a), a)


def test_negative_strides(rng):
    a = rng.random((6, 6, 1)).astype(np.float32)[::-1, ::-1]
    assert np.array_equal(passthrough(a), a)


def test_float32_input_is_not_copied(rng):
    a = rng.random((64, 48, 3)).astype(np.float32)
    out = passthrough(a)
    # The output array reads the very memory of the input: no copy in, none out.
    assert out.__array_interface__["data"][0] == a.__array_interface__["data"][0]
    assert np.shares_memory(out, a)


def test_run_node_reads_float32_input_in_place(rng):
    a = rng.random((16, 16, 3)).astype(np.float32)
    out = mg.run_node("levels", {"image": a}, {})  # defaults: identity levels
    assert not np.shares_memory(out["image"], a)  # a new image is made by the kernel ...
    assert np.allclose(out["image"], a, atol=1e-6)  # ... from the input read in place


def test_returned_images_are_read_only(rng):
    out = passthrough(rng.random((4, 4, 1)).astype(np.float32))
    with pytest.raises(ValueError):
        out[0, 0, 0] = 1.0
    out.copy()[0, 0, 0] = 1.0  # a copy is editable


def test_input_array_outlives_the_caller(rng):
    g = mg.Graph()
    src = g.add_array("src", rng.random((8, 8, 1)).astype(np.float32) + 2.0)  # only the graph holds it
    import gc
    gc.collect()
    assert g.evaluate([src.image])["src.image"].min() >= 2.0


@pytest.mark.parametrize("bad, what", [
    (np.zeros((4, 4), dtype=np.int32), "dtype int32"),
    (np.zeros((4, 4), dtype=bool), "dtype bool"),
    (np.zeros((4, 4), dtype=np.complex64), "dtype complex64"),
    (np.zeros(16, dtype=np.float32), "1 dimensions"),
    (np.zeros((2, 2, 2, 2), dtype=np.float32), "4 dimensions"),
    (np.zeros((0, 4), dtype=np.float32), "empty"),
    ([[0.0, 1.0]], "got list"),
])
def test_bad_arrays_are_type_errors_naming_the_parameter(bad, what):
    with pytest.raises(TypeError, match=what) as e:
        mg.run_node("levels", {"image": bad}, {})
    assert "input 'image'" in str(e.value)
    assert isinstance(e.value, mg.ArrayTypeError) and isinstance(e.value, mg.Error)


def test_bad_array_in_add_array_names_the_node():
    with pytest.raises(TypeError, match=r"add_array\('px'\)"):
        mg.Graph().add_array("px", np.zeros((3, 3), dtype=np.int64))
