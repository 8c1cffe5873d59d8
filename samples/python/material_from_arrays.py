"""A material built from numpy arrays, then previewed: the design sheet and a sphere, as PNG files.

    /usr/bin/python3 samples/python/material_from_arrays.py OUT_DIR [--size N] [--preview-size N]

Two specular maps (a broad warm lobe and a sharp white one) are mixed by a striped index map; the height is
a ripple. Previews come back as linear float32 arrays and are written display-encoded by save_image.
"""
from __future__ import annotations

import argparse
import pathlib
import sys
from typing import List, Optional

import numpy as np

import matgraph as mg


def make_material(size: int) -> mg.Material:
    """Diffuse, height, two specular maps and the index that mixes them, all from arrays."""
    y, x = np.mgrid[0:size, 0:size].astype(np.float32) / np.float32(size)
    stripes = (np.sin(x * 6 * np.pi) > 0).astype(np.float32)
    diffuse = np.stack([0.35 + 0.3 * stripes, 0.25 + 0.1 * stripes, 0.2 + 0.05 * y], axis=2).astype(np.float32)
    height = (0.5 + 0.25 * np.sin(x * 10 * np.pi) * np.cos(y * 8 * np.pi)).astype(np.float32)
    index = np.stack([1 - stripes, stripes], axis=2)
    broad = mg.run_node("specular_lobe", {}, {"width": 25.0, "intensity": 0.4, "color": [1.0, 0.8, 0.6],
                                              "size": 64})["map"]
    sharp = mg.run_node("specular_lobe", {}, {"width": 6.0, "intensity": 2.0, "size": 64})["map"]
    m = mg.Material(diffuse=diffuse, height=height, specular=[broad, sharp], index=index, depth=0.03)
    m.tilt = [(0.0, 0.0), (0.5, 0.6), (1.0, 1.0)]
    return m


def main(argv: Optional[List[str]] = None) -> int:
    """Command-line entry point; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out", type=pathlib.Path)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--preview-size", type=int, default=256)
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    try:
        m = make_material(a.size)
        problems = m.validate()
        if problems:
            raise mg.ValidationError("\n".join(problems), problems)
        sheet = mg.preview_sheet(m, viewport_size=max(16, a.preview_size // 3))
        sphere = mg.object_preview(m, "sphere", size=a.preview_size, light=(-35.0, 35.0))
        for name, img in (("sheet", sheet), ("sphere", sphere)):
            mg.run_node("save_image", {"image": np.clip(img, 0.0, 1.0)}, {"file": str(a.out / f"{name}.png")})
        m.save(a.out / "stripes.material")
    except mg.Error as e:
        print(f"material_from_arrays: {e}", file=sys.stderr)
        return 1
    print(f"sheet {sheet.shape}, sphere {sphere.shape}, material in {a.out / 'stripes.material'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
