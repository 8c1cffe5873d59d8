"""Batch-convert a folder of photos to material folders with the default creation flow, with a progress bar.

    /usr/bin/python3 samples/python/batch_convert.py PHOTOS_DIR OUT_DIR [--set node.param=value ...]

One Graph is loaded once and re-evaluated per photo: only photo.file and save.dir change, so its cache and
buffers are reused. tqdm (python3-tqdm) draws the bar when installed.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys
from typing import Any, Iterable, List, Optional

import matgraph as mg

HERE = pathlib.Path(__file__).resolve().parent
FLOW = HERE.parent / "graphs" / "single_photo.json"
PHOTO_SUFFIXES = {".png", ".jpg", ".jpeg", ".tif", ".tiff", ".exr"}


def progress_bar(items: List[pathlib.Path]) -> Iterable[pathlib.Path]:
    """The photos wrapped in a tqdm bar, or unchanged when tqdm is not installed."""
    try:
        from tqdm import tqdm  # type: ignore[import]
    except ImportError:
        return items
    bar: Iterable[pathlib.Path] = tqdm(items, unit="photo", file=sys.stderr)
    return bar


def convert(photos: List[pathlib.Path], out_dir: pathlib.Path, settings: List[str]) -> List[pathlib.Path]:
    """Runs the creation flow on every photo; returns the material folders written."""
    g = mg.Graph.load(FLOW)
    for s in settings:
        target, _, value = s.partition("=")
        node, _, param = target.rpartition(".")
        parsed: Any = json.loads(value) if value[:1] in "[{-.0123456789tfn" else value
        g[node][param] = parsed
    written = []
    for photo in progress_bar(photos):
        folder = out_dir / (photo.stem + ".material")
        g["photo"]["file"] = str(photo.resolve())
        g["save"]["dir"] = str(folder.resolve())
        g.evaluate(["save.dir"])
        written.append(folder)
    return written


def main(argv: Optional[List[str]] = None) -> int:
    """Command-line entry point; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("photos", type=pathlib.Path)
    ap.add_argument("out", type=pathlib.Path)
    ap.add_argument("--set", action="append", default=[], metavar="node.param=value")
    a = ap.parse_args(argv)
    photos = sorted(p for p in a.photos.iterdir() if p.suffix.lower() in PHOTO_SUFFIXES)
    if not photos:
        print(f"batch_convert: no photos in {a.photos}", file=sys.stderr)
        return 1
    a.out.mkdir(parents=True, exist_ok=True)
    try:
        done = convert(photos, a.out, a.set)
    except mg.Error as e:
        print(f"batch_convert: {e}", file=sys.stderr)
        return 1
    print(f"{len(done)} materials written to {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
