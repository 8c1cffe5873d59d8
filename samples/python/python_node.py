"""A node written in Python, used in a graph next to C++ nodes.

    /usr/bin/python3 samples/python/python_node.py [PHOTO] [-o NORMALS.exr] [--size N]

`py_vignette` darkens an image towards its corners; the graph feeds a photo (or a generated pattern) through
it into grayscale_to_height and sobel_normal. The Python function receives numpy arrays and returns them.
"""
from __future__ import annotations

import argparse
import pathlib
import sys
from typing import Dict, List, Optional

import numpy as np
import numpy.typing as npt

import matgraph as mg

Image = npt.NDArray[np.float32]


@mg.node("py_vignette", inputs={"image": ("image", "the image")},
         params={"strength": (0.5, 0.0, 1.0, "darkening at the corners")},
         outputs={"image": ("image", "the image, darker towards the corners")},
         doc="Darkens an image towards its corners (a Python node).")
def vignette(image: Image, strength: float) -> Dict[str, Image]:
    """The node's kernel: numpy in, numpy out."""
    h, w = image.shape[:2]
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    r2 = ((x - w / 2) / (w / 2)) ** 2 + ((y - h / 2) / (h / 2)) ** 2
    falloff = 1.0 - strength * np.clip(r2 / 2.0, 0.0, 1.0)
    return {"image": (image * falloff[..., None]).astype(np.float32)}


def build(photo: Optional[pathlib.Path], size: int) -> mg.Graph:
    """The graph: source -> py_vignette -> grayscale_to_height -> sobel_normal."""
    g = mg.Graph()
    if photo is not None:
        src = g.add("load_image", "photo", file=str(photo.resolve()))
        image = src.image
    else:
        pattern = g.add("cell_pattern", "cells", width=size, height=size, cells=6)
        image = pattern.color
    v = g.add("py_vignette", "vignette", image=image, strength=0.6)
    h = g.add("grayscale_to_height", "height", image=v.image, blur=0.7)
    n = g.add("sobel_normal", "normal", height=h.height, depth=0.03)
    g.set_output("normal", n.normal)
    return g


def main(argv: Optional[List[str]] = None) -> int:
    """Command-line entry point; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("photo", nargs="?", type=pathlib.Path)
    ap.add_argument("-o", "--output", type=pathlib.Path)
    ap.add_argument("--size", type=int, default=256)
    a = ap.parse_args(argv)
    try:
        g = build(a.photo, a.size)
        normal = g.evaluate(["normal.normal"])["normal.normal"]
        if a.output:
            mg.run_node("save_image", {"image": normal}, {"file": str(a.output), "kind": "data", "bits": "float"})
    except mg.Error as e:
        print(f"python_node: {e}", file=sys.stderr)
        return 1
    print(f"normal map {normal.shape}, mean z {float(normal[..., 2].mean()):.4f}; nodes: "
          + ", ".join(f"{n['id']} {n['seconds'] * 1e3:.2f} ms" for n in g.report["nodes"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
