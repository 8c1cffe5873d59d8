"""The package: layout, `python3 -m matgraph`, `cmake --install`, stubs, docstrings, mypy on the samples."""
import ast
import inspect
import json
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

import matgraph as mg

PKG = pathlib.Path(os.path.abspath(mg.__file__)).parent  # the assembled package (its .py files are links)
BUILD = pathlib.Path(os.environ.get("MATGRAPH_BUILD_DIR", PKG.parents[1]))


def run(*args, env=None, cwd=None):
    return subprocess.run(list(args), capture_output=True, text=True, env=env, cwd=cwd, timeout=300)


def test_package_layout():
    names = {p.name for p in PKG.iterdir()}
    assert {"__init__.py", "__main__.py", "__init__.pyi", "py.typed", "errors.py", "graph.py"} <= names
    assert any(n.startswith("_matgraph") and n.endswith(".so") for n in names)
    assert mg._matgraph.__name__ == "matgraph._matgraph"


def test_python_m_matgraph_mirrors_the_cli():
    from matgraph.__main__ import cli_path
    cli = cli_path()
    assert cli and os.access(cli, os.X_OK)
    ours = run(sys.executable, "-m", "matgraph", "--help")
    theirs = run(cli, "--help")
    assert ours.returncode == 0 and ours.stdout == theirs.stdout
    for sub in ("create", "run", "node", "nodes", "preview", "render"):
        assert sub in ours.stdout
    listed = json.loads(run(sys.executable, "-m", "matgraph", "nodes", "--json").stdout)
    text = json.dumps(listed)
    assert "sobel_normal" in text
    bad = run(sys.executable, "-m", "matgraph", "no-such-command")
    assert bad.returncode != 0


def test_cmake_install_into_a_prefix(tmp_path):
    if not (BUILD / "CMakeCache.txt").exists():
        pytest.fail(f"no build folder at {BUILD} (set MATGRAPH_BUILD_DIR)")
    prefix = tmp_path / "prefix"
    r = run("cmake", "--install", str(BUILD), "--prefix", str(prefix), "--component", "python")
    assert r.returncode == 0, r.stderr
    inits = list(prefix.glob("lib/python3*/*-packages/matgraph/__init__.py"))
    assert len(inits) == 1
    site = inits[0].parents[1]
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "MATGRAPH_CLI", "LD_LIBRARY_PATH")}
    env["PYTHONPATH"] = str(site)
    code = ("import matgraph as mg, numpy as np; "
            "print(mg.__file__); "
            "print(mg.run_node('invert', {'image': np.zeros((2, 2), np.float32)})['image'].max())")
    r = run(sys.executable, "-c", code, env=env, cwd=str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[0].startswith(str(site))
    assert float(r.stdout.splitlines()[1]) == pytest.approx(1.0)
    r = run(sys.executable, "-m", "matgraph", "--help", env=env, cwd=str(tmp_path))
    assert r.returncode == 0 and "render" in r.stdout


def stub_names():
    tree = ast.parse((PKG / "__init__.pyi").read_text())
    names = set()
    for n in tree.body:
        if isinstance(n, (ast.ClassDef, ast.FunctionDef)):
            names.add(n.name)
        elif isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name):
            names.add(n.target.id)
        elif isinstance(n, ast.Assign):
            names.update(t.id for t in n.targets if isinstance(t, ast.Name))
    return names


def test_stubs_cover_every_public_name():
    missing = [n for n in mg.__all__ if n not in stub_names()]
    assert missing == []


def test_every_public_name_has_a_docstring():
    undocumented = []
    for name in mg.__all__:
        obj = getattr(mg, name)
        if name.startswith("__"):
            continue
        if not (inspect.getdoc(obj) or "").strip():
            undocumented.append(name)
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                if (callable(member) or isinstance(member, property)) and not (inspect.getdoc(member) or "").strip():
                    undocumented.append(f"{name}.{attr}")
    assert undocumented == []


def test_mypy_strict_on_the_samples(repo):
    if shutil.which("mypy") is None and run(sys.executable, "-m", "mypy", "--version").returncode != 0:
        pytest.fail("mypy is not installed (scripts/setup-deps.sh installs python3-mypy)")
    samples = sorted(str(p) for p in (repo / "samples/python").glob("*.py"))
    env = dict(os.environ, MYPYPATH=str(PKG.parent))
    r = run(sys.executable, "-m", "mypy", "--strict", "--no-incremental", "--cache-dir", os.devnull, *samples,
            env=env)
    assert r.returncode == 0, r.stdout + r.stderr


def test_ctrl_c_cancels_an_evaluation_cleanly(tmp_path):
    script = tmp_path / "interrupt.py"
    script.write_text(
        "import os, signal, threading, time\n"
        "import numpy as np, matgraph as mg\n"
        "@mg.node('py_slow', inputs={'image': 'image'}, outputs={'image': 'image'})\n"
        "def slow(image):\n    time.sleep(0.3)\n    return image\n"
        "g = mg.Graph()\n"
        "prev = g.add_array('src', np.zeros((4, 4), np.float32)).image\n"
        "for i in range(10):\n    prev = g.add('py_slow', f's{i}', image=prev).image\n"
        "threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT)).start()\n"
        "t0 = time.perf_counter()\n"
        "try:\n    g.evaluate([prev])\n    print('finished')\n"
        "except KeyboardInterrupt:\n    print('interrupted after %.2f s' % (time.perf_counter() - t0))\n"
        "print('again', sorted(g.evaluate(['s0.image'])))\n")
    r = run(sys.executable, str(script))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("interrupted after")
    assert float(lines[0].split()[2]) < 1.5  # 10 nodes x 0.3 s would be 3 s
    assert lines[1] == "again ['s0.image']"


def test_plugin_nodes_load_and_run():
    plugin_dir = os.environ.get("MATGRAPH_TEST_PLUGIN_DIR") or str(BUILD / "test_plugins")
    if not pathlib.Path(plugin_dir).is_dir():
        pytest.fail(f"no test plug-in folder {plugin_dir} (ctest sets MATGRAPH_TEST_PLUGIN_DIR)")
    mg.load_plugins(plugin_dir)
    assert "plugin_scale" in mg.nodes()
    assert mg.run_node("plugin_scale", {"value": 1.5}, {"factor": 3.0})["value"] == pytest.approx(4.5)
