"""Previews and renders of a Material as float32 arrays; progress, cancel and bad inputs."""
import json
import pickle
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


def test_the_glossy_sample_scene_renders_its_plates_as_ggx(repo):
    # samples/scenes/veach_mis.json: diffuse walls (0.4) and four GGX plates (colour 0.7, the albedo AOV).
    out = mg.render(repo / "samples/scenes/veach_mis.json", spp=4, width=32, height=24, aovs=True)
    assert np.isfinite(out["beauty"]).all() and out["beauty"].max() > 1.0  # lights and their highlights
    albedo = out["albedo"][..., 0].ravel()
    assert (np.abs(albedo - 0.7) < 1e-4).sum() > 40, "pixels wholly on a plate"
    assert (np.abs(albedo - 0.4) < 1e-4).sum() > 100, "pixels wholly on the floor or wall"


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


CHANNELS = ("beauty", "albedo", "normal", "depth", "spp", "variance")


def test_tiles_and_sample_ranges_merge_bit_identically(material, repo, tmp_path):
    scene = mg.load_scene(repo / "samples/scenes/sphere_sky.json", material)
    kw = dict(spp=6, width=20, height=14, threads=2)
    whole = mg.render(scene, film=True, **kw)
    assert not whole.is_part and (whole.width, whole.height) == (20, 14)
    # Two tiles, the second split again into two sample ranges, one part through an EXR file.
    top = mg.render(scene, tile=(0, 0, 20, 5), film=True, **kw)
    low_a = mg.render(scene, tile=(0, 5, 20, 14), samples=(0, 4), film=True, **kw)
    low_b = mg.render(scene, tile=(0, 5, 20, 14), samples=(4, 2), film=True, **kw)
    assert top.is_part and (top.x, top.y, top.width, top.height) == (0, 0, 20, 5)
    assert (low_b.sample_first, low_b.sample_count, low_b.spp_total) == (4, 2, 6)
    assert top.render_key == low_b.render_key == whole.render_key
    low_b.write(tmp_path / "low_b.exr")
    top = pickle.loads(pickle.dumps(top))  # as a Dask result travels: the sums exactly
    assert top.is_part and (top.x, top.y, top.width, top.height, top.render_key) == (0, 0, 20, 5, whole.render_key)
    merged = mg.merge_parts([low_a, tmp_path / "low_b.exr", top])
    for c in CHANNELS:  # every float of every channel
        assert np.array_equal(getattr(merged, c), getattr(whole, c)), c
    # The arrays of a tile are the whole render's pixels.
    tile = mg.render(repo / "samples/scenes/sphere_sky.json", material, tile=(3, 2, 9, 7), **kw)
    assert np.array_equal(tile, whole.beauty[2:7, 3:9])


def test_merge_parts_refuses_parts_that_do_not_fit(material, repo):
    scene = mg.load_scene(repo / "samples/scenes/sphere_sky.json", material)
    kw = dict(width=12, height=8, film=True)
    a = mg.render(scene, spp=2, tile=(0, 0, 12, 4), **kw)
    b = mg.render(scene, spp=2, tile=(0, 4, 12, 8), **kw)
    with pytest.raises(mg.Error, match="missing"):
        mg.merge_parts([a])
    with pytest.raises(mg.Error, match="overlaps"):
        mg.merge_parts([a, b, mg.render(scene, spp=2, tile=(0, 3, 12, 5), **kw)])
    with pytest.raises(mg.Error, match="spp"):
        mg.merge_parts([a, mg.render(scene, spp=3, tile=(0, 4, 12, 8), **kw)])
    other = mg.load_scene(repo / "samples/scenes/sphere_sky.json", material.copy())
    other_m = material.copy()
    other_m.depth = 0.05  # another material: another render key
    c = mg.render(mg.load_scene(repo / "samples/scenes/sphere_sky.json", other_m), spp=2, tile=(0, 4, 12, 8), **kw)
    with pytest.raises(mg.Error, match="render key"):
        mg.merge_parts([a, c])
    # A copy of the same material is the same render.
    assert mg.render(other, spp=2, tile=(0, 4, 12, 8), **kw).render_key == b.render_key
    with pytest.raises(mg.Error, match="no sample sums"):
        mg.merge_parts([a, mg.render(scene, spp=2, **kw)])
    with pytest.raises(mg.ParameterError, match="tile"):
        mg.render(scene, tile=(4, 0, 2, 8))
    with pytest.raises(TypeError, match="tile"):
        mg.render(scene, tile=(0, 0, 4))
    with pytest.raises(mg.Error, match="outside"):
        mg.render(scene, width=12, height=8, tile=(0, 0, 13, 8))
    with pytest.raises(TypeError, match="Scene"):
        mg.render(scene, material)
    state = a.__getstate__()
    state["sums"] = state["sums"][:-16]  # a damaged pickle is refused, not read past its end
    with pytest.raises(mg.Error, match="wrong size"):
        mg.Film.__new__(mg.Film).__setstate__(state)


def test_film_writes_exr_and_png(material, repo, tmp_path):
    film = mg.render(repo / "samples/scenes/sphere_sky.json", material, spp=2, width=10, height=6, film=True)
    film.write(tmp_path / "r.exr")
    film.write(tmp_path / "r.png")
    assert (tmp_path / "r.exr").stat().st_size > 0 and (tmp_path / "r.png").read_bytes()[:4] == b"\x89PNG"
    assert not list(tmp_path.glob(".*"))  # no temporary files left
    with pytest.raises(mg.IOError):
        film.write(tmp_path / "r.png" / "r.exr")  # a file where the folder should be


def test_set_threads_caps_the_process(material):
    try:
        mg.set_threads(1)
        assert mg._matgraph.threads() == 1
        one = mg.object_preview(material, size=32)
    finally:
        mg.set_threads(0)
    assert mg._matgraph.threads() >= 1
    assert np.array_equal(one, mg.object_preview(material, size=32))  # results do not depend on threads
    with pytest.raises(mg.ParameterError):
        mg.set_threads(-1)


def test_write_preview_matches_the_cli_writer(material, tmp_path):
    mg.write_preview(mg.object_preview(material, size=32), tmp_path / "o.png")
    assert (tmp_path / "o.png").read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(mg.Error, match="write_preview"):
        mg.write_preview(mg.object_preview(material, size=32), tmp_path / "o.unknownext")


def test_film_reports_what_each_objects_height_map_became(material, repo, tmp_path):
    scene = json.loads((repo / "samples/scenes/sphere_sky.json").read_text())
    scene["render"]["meso"] = "displacement"
    path = tmp_path / "displaced.json"
    path.write_text(json.dumps(scene))
    small = mg.render(path, material, spp=1, width=24, height=24, film=True)
    large = mg.render(path, material, spp=1, width=96, height=96, film=True)
    ball, ground = large.objects
    assert (ball["name"], ground["name"]) == ("ball", "ground")
    assert ground["meso"] == "flat" and ground["reason"] == "no height map"  # a plain Lambertian colour
    assert ball["meso"] == ("displacement" if ball["relief_px"] >= 1.0 else "normal")
    assert ball["summary"].startswith("ball: ")
    # Four times the pixels across: four times the relief on screen, and no coarser tessellation.
    assert ball["relief_px"] == pytest.approx(4.0 * small.objects[0]["relief_px"], rel=1e-3)
    assert ball["level"] >= small.objects[0]["level"]
    assert pickle.loads(pickle.dumps(large)).objects == large.objects  # as a Dask result travels
