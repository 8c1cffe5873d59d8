"""Previews and renders of a Material as float32 arrays; progress, cancel and bad inputs."""
import json
import threading

import numpy as np
import pytest

import matgraph as mg


def test_object_preview_sphere(material):
    img = mg.object_preview(material, "sphere", size=48)
    assert img.dtype == np.float32 and img.shape == (48, 48, 3)
    assert np.isfinite(img).all()
    centre, corner = img[24, 24].mean(), img[1, 1].mean()
    assert centre > corner  # the lit sphere is brighter than the background


def test_object_preview_light_moves_the_highlight(material):
    left = mg.object_preview(material, size=48, light=(-80.0, 0.0))
    right = mg.object_preview(material, size=48, light=(80.0, 0.0))
    lum_l = left.mean(axis=2)
    assert lum_l[:, :24].sum() > lum_l[:, 24:].sum()
    lum_r = right.mean(axis=2)
    assert lum_r[:, 24:].sum() > lum_r[:, :24].sum()


def test_preview_sheet(material):
    sheet = mg.preview_sheet(material, viewport_size=16, labels=False)
    assert sheet.dtype == np.float32 and sheet.ndim == 3 and sheet.shape[2] == 3
    assert np.isfinite(sheet).all() and sheet.max() > 0.0


def test_preview_sheet_with_one_light_differs(material):
    a = mg.preview_sheet(material, viewport_size=16, labels=False)
    b = mg.preview_sheet(material, light=(-35, 35), viewport_size=16, labels=False)
    assert a.shape == b.shape and not np.allclose(a, b)


def test_preview_progress_and_cancel(material):
    seen = []
    mg.object_preview(material, size=32, progress=lambda d, t, l: seen.append((d, t, l)))
    assert seen[-1] == (1, 1, "object_preview")
    ev = threading.Event()
    ev.set()
    with pytest.raises(mg.CancelledError):
        mg.preview_sheet(material, viewport_size=16, cancel=ev)


def test_preview_bad_inputs(material):
    with pytest.raises(mg.ParameterError, match="shape"):
        mg.object_preview(material, "teapot")
    with pytest.raises(mg.ParameterError, match="size"):
        mg.object_preview(material, size=2)
    with pytest.raises(TypeError, match="light"):
        mg.object_preview(material, light=35)
    with pytest.raises(mg.ParameterError, match="meso"):
        mg.preview_sheet(material, meso="bumpy")
    with pytest.raises(mg.ValidationError) as e:
        mg.object_preview(mg.Material())  # no specular map
    assert e.value.messages


def test_render_with_material(material, repo):
    path = repo / "samples/scenes/sphere_sky.json"
    img = mg.render(path, material=material, spp=2, width=24, height=16)
    assert img.dtype == np.float32 and img.shape == (16, 24, 3)
    assert np.isfinite(img).all() and img.max() > 0


def test_render_aovs_and_progress(material, repo):
    seen = []
    out = mg.render(repo / "samples/scenes/sphere_sky.json", material=material, spp=2, width=16, height=12,
                    aovs=True, progress=lambda d, t, l: seen.append(d))
    assert set(["beauty", "albedo", "normal", "depth", "spp", "variance"]) <= set(out)
    assert out["depth"].shape == (12, 16, 1) and out["normal"].shape == (12, 16, 3)
    assert seen and seen[-1] <= 1000 and all(a <= b for a, b in zip(seen, seen[1:]))


def test_render_cancel(material, repo):
    ev = threading.Event()
    ev.set()
    with pytest.raises(mg.CancelledError):
        mg.render(repo / "samples/scenes/sphere_sky.json", material=material, spp=2, width=16, height=12, cancel=ev)


def test_render_bad_inputs(tmp_path, material, repo):
    with pytest.raises(mg.IOError, match="nowhere.json"):
        mg.render(tmp_path / "nowhere.json")
    with pytest.raises(mg.ParameterError, match="spp"):
        mg.render(repo / "samples/scenes/sphere_sky.json", spp=-3)
    with pytest.raises(TypeError, match="material"):
        mg.render(repo / "samples/scenes/sphere_sky.json", material="rust")
