"""Shared fixtures of the Python tests: small arrays, a valid material, the repository's folders."""
import os
import pathlib

import numpy as np
import pytest

import matgraph as mg

REPO = pathlib.Path(os.environ.get("MATGRAPH_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))


@pytest.fixture
def repo():
    return REPO


@pytest.fixture
def rng():
    return np.random.default_rng(7)


def lobe(size=32, intensity=1.0, color=(1.0, 1.0, 1.0)):
    """A specular map made by the specular_lobe node (a dot at the disc's centre)."""
    return mg.run_node("specular_lobe", {}, {"shape": "dot", "width": 20.0, "intensity": intensity,
                                             "color": list(color), "size": size})["map"]


@pytest.fixture
def material(rng):
    h, w = 24, 32
    diffuse = rng.random((h, w, 3)).astype(np.float32) * 0.8
    height = rng.random((h, w)).astype(np.float32)
    return mg.Material(diffuse=diffuse, height=height, specular=[lobe()], depth=0.02)
