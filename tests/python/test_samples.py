"""The examples in samples/python run on small inputs and produce what they promise."""
import csv
import os
import subprocess
import sys

import numpy as np

import matgraph as mg


def run_sample(repo, name, *args):
    r = subprocess.run([sys.executable, str(repo / "samples/python" / name), *map(str, args)], capture_output=True,
                       text=True, timeout=300, env=dict(os.environ, MPLBACKEND="Agg"))
    assert r.returncode == 0, r.stdout + r.stderr
    return r


def small_photo(path, seed, size=48):
    rng = np.random.default_rng(seed)
    img = (rng.random((size, size, 3)) * 0.5 + 0.25).astype(np.float32)
    mg.run_node("save_image", {"image": img}, {"file": str(path)})


def test_batch_convert(repo, tmp_path):
    photos = tmp_path / "photos"
    photos.mkdir()
    for i in range(2):
        small_photo(photos / f"p{i}.png", i)
    run_sample(repo, "batch_convert.py", photos, tmp_path / "out", "--set", "specular.feather=4",
               "--set", "height.contrast=0.3")
    for i in range(2):
        m = mg.Material.load(tmp_path / "out" / f"p{i}.material")
        assert m.diffuse.shape == (48, 48, 3) and m.validate() == []


def test_batch_convert_reports_an_empty_folder(repo, tmp_path):
    r = subprocess.run([sys.executable, str(repo / "samples/python/batch_convert.py"), str(tmp_path),
                        str(tmp_path / "out")], capture_output=True, text=True)
    assert r.returncode == 1 and "no photos" in r.stderr


def test_sweep_chart(repo, tmp_path):
    run_sample(repo, "sweep_chart.py", tmp_path, "--size", "64", "--values", "256,2048", "--repeats", "1")
    rows = list(csv.DictReader(open(tmp_path / "sweep.csv")))
    assert [int(r["max_samples"]) for r in rows] == [256, 2048]
    assert float(rows[1]["error"]) == 0.0  # the largest value is the reference
    assert all(float(r["seconds"]) > 0 for r in rows)
    assert (tmp_path / "sweep.png").stat().st_size > 1000


def test_python_node_sample(repo, tmp_path):
    r = run_sample(repo, "python_node.py", "--size", "32", "-o", tmp_path / "n.exr")
    assert "vignette" in r.stdout
    n = mg.run_node("load_image", {}, {"file": str(tmp_path / "n.exr"), "kind": "data"})["image"]
    assert n.shape == (32, 32, 3) and np.allclose(np.linalg.norm(n, axis=2), 1.0, atol=1e-3)


def test_material_from_arrays_sample(repo, tmp_path):
    run_sample(repo, "material_from_arrays.py", tmp_path, "--size", "32", "--preview-size", "48")
    assert (tmp_path / "sheet.png").stat().st_size > 0 and (tmp_path / "sphere.png").stat().st_size > 0
    sphere = mg.run_node("load_image", {}, {"file": str(tmp_path / "sphere.png")})["image"]
    assert sphere.shape == (48, 48, 3)
    m = mg.Material.load(tmp_path / "stripes.material")
    assert len(m.specular) == 2
