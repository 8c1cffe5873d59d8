"""matgraph: artist-friendly material design from Python.

Build node graphs in code (:class:`Graph`), feed numpy arrays in, define nodes in Python (:func:`node`), edit
materials as arrays (:class:`Material`), and get previews and path-traced renders back as arrays.

Array conventions: float32 and float64 arrays are linear values; uint8 and uint16 arrays are scaled to 0..1
(as OIIO does); ``(h, w)`` is one channel and ``(h, w, c)`` has c channels; any memory layout works (a
C-contiguous float32 array is used without a copy). Anything else raises :class:`ArrayTypeError` (a
TypeError) naming the parameter. Images come back as read-only float32 ``(h, w, c)`` arrays; ``.copy()`` one
to edit it.

Long calls (:meth:`Graph.evaluate`, :func:`run_node`, :func:`render`, :func:`preview_sheet`,
:func:`object_preview`) take ``progress(done, total, label)``, called on the calling thread, and ``cancel``,
anything with ``is_set()`` such as a ``threading.Event``; Ctrl-C cancels them cleanly (KeyboardInterrupt once
the C++ side has stopped).
"""
from __future__ import annotations

import importlib as _importlib
import os as _os
import warnings as _warnings
from typing import Any, Callable, Dict, Mapping, Optional, Sequence, Tuple, Union

from . import _matgraph
from .errors import (ArrayTypeError, CancelledError, Error, GraphError, IOError, NodeError, NodeIOError,
                     ParameterError, ValidationError)
from .graph import Graph, Node, Output
from .material import MAP_NAMES, Material, MaterialMaps
from .nodes import NodeInfo, ParamInfo, PortInfo, node, node_info, nodes

__version__ = "0.2.0"

ProgressCallback = Callable[[int, int, str], Any]
PathLike = Union[str, "_os.PathLike[str]"]


def run_node(type: str, inputs: Optional[Mapping[str, Any]] = None, params: Optional[Mapping[str, Any]] = None, *,
             threads: int = 0, progress: Optional[ProgressCallback] = None, cancel: Any = None) -> Dict[str, Any]:
    """Runs one node on in-memory values and returns ``{output: value}``.

    ``inputs`` maps input names to arrays (images), Materials, numbers or strings (a list input, such as
    material_assemble's ``specular``, to a list of them); ``params`` maps parameter
    names to values, checked against the declaration (ParameterError). A float32 C-contiguous input array is
    not copied. Raises NodeError (with ``node`` = the type and ``port``) when the kernel fails.
    """
    return dict(_matgraph.run_node(type, dict(inputs or {}), dict(params or {}), threads, progress, cancel))


def preview_sheet(material: Material, light: Optional[Tuple[float, float]] = None, *,
                  layout: Union[None, PathLike, Dict[str, Any]] = None, viewport_size: int = 0, labels: bool = True,
                  meso: str = "pom", min_layers: int = 8, max_layers: int = 32, self_shadow: bool = True,
                  intensity: float = 3.14159265, progress: Optional[ProgressCallback] = None,
                  cancel: Any = None) -> Any:
    """The specular design sheet (docs/previews.md) as a float32 (h, w, 3) linear RGB array.

    Each of the nine viewports has its own light and view; ``light=(azimuth, elevation)`` in degrees (the
    object preview's convention) lights all of them with one light instead. ``layout`` is a layout file or
    dict, ``viewport_size`` overrides its size (0 = keep). Raises ValidationError for an invalid material.
    """
    if layout is not None and not isinstance(layout, dict):
        layout = _os.fspath(layout)
    return _matgraph.preview_sheet(material, light, layout, viewport_size, labels, meso, min_layers, max_layers,
                                   self_shadow, intensity, progress, cancel)


def object_preview(material: Material, shape: str = "sphere", *, size: int = 512,
                   light: Tuple[float, float] = (-35.0, 35.0), uv_scale: float = 0.0, meso: str = "pom",
                   min_layers: int = 8, max_layers: int = 32, self_shadow: bool = True,
                   intensity: float = 3.14159265, progress: Optional[ProgressCallback] = None,
                   cancel: Any = None) -> Any:
    """The object preview ("sphere" or "plane", size x size) as a float32 (h, w, 3) linear RGB array, under
    one directional light at ``light=(azimuth, elevation)`` degrees (azimuth 0 = from the camera, 90 = from
    the right; elevation 90 = from above). ``uv_scale`` 0 = automatic texture repeats."""
    return _matgraph.object_preview(material, shape, size, light, uv_scale, meso, min_layers, max_layers,
                                    self_shadow, intensity, progress, cancel)


Scene = _matgraph.Scene
Film = _matgraph.Film


def load_scene(scene: PathLike, material: Optional[Material] = None) -> Scene:
    """Reads a scene file (samples/scenes) once, ``material`` replacing its first material, for several
    :func:`render` calls (the tiles of one image, say) without reading it again. Read-only: renders on
    several threads may share it."""
    return _matgraph.load_scene(_os.fspath(scene), material)


def render(scene: Union[PathLike, Scene], material: Optional[Material] = None, *, spp: int = 0, width: int = 0,
           height: int = 0, max_depth: int = 0, seed: int = -1, threads: int = 0, time_limit: float = 0.0,
           aovs: bool = False, tile: Optional[Tuple[int, int, int, int]] = None,
           samples: Optional[Tuple[int, int]] = None, film: bool = False,
           progress: Optional[ProgressCallback] = None, cancel: Any = None) -> Any:
    """Path traces a scene file (samples/scenes) or a :func:`load_scene` Scene with Embree; ``material``
    replaces the scene's first material (with a file; a Scene has its material already).

    Zero settings keep the scene's own. ``tile=(x0, y0, x1, y1)`` renders only the pixels x0 <= x < x1,
    y0 <= y < y1 of the full image and ``samples=(first, count)`` only those sample indices; every sample is
    keyed on its pixel in the full image and its index, so a tile's pixels are the whole render's.

    Returns the beauty as a float32 (h, w, 3) linear RGB array, or with ``aovs=True`` a dict: beauty, albedo,
    normal (h, w, 3), depth, spp, variance (h, w, 1), seconds, samples, rays. With ``film=True`` it returns
    the :class:`Film` instead: its arrays, statistics and placement, ``write(path)`` (an EXR with every channel
    and metadata as ``matgraph render`` writes, or a display PNG by extension) and, for a tile or sample range,
    the exact sample sums that :func:`merge_parts` adds up. Progress reports thousandths of the render; cancel
    stops between passes (CancelledError).
    """
    if isinstance(scene, Scene):
        if material is not None:
            raise TypeError("render: a Scene carries its material already (give it to load_scene)")
    else:
        scene = load_scene(scene, material)
    f = _matgraph.render_film(scene, spp, width, height, max_depth, seed, threads, time_limit, tile, samples,
                              progress, cancel)
    if film:
        return f
    if not aovs:
        return f.beauty
    return {"beauty": f.beauty, "albedo": f.albedo, "normal": f.normal, "depth": f.depth, "spp": f.spp,
            "variance": f.variance, "seconds": f.seconds, "samples": f.samples, "rays": f.rays}


def merge_parts(parts: Sequence[Union[Film, PathLike]]) -> Film:
    """Joins the parts of a split render (Films from ``render(..., tile=..., samples=..., film=True)`` or part
    EXRs from ``matgraph render --tile/--samples``) into the whole :class:`Film`, bit-identical to rendering
    it at once: the parts' fixed-point sums are added and resolved as the whole render resolves its own
    (render/trace/merge.h, as ``matgraph merge``). Parts of different renders (size, spp, scene, material,
    settings), overlapping parts and missing parts raise Error naming the part."""
    return _matgraph.merge_parts([p if isinstance(p, Film) else _os.fspath(p) for p in parts])


def write_preview(image: Any, path: PathLike) -> None:
    """Writes a preview image (from :func:`preview_sheet` or :func:`object_preview`) as ``matgraph preview``
    does: through the display view (OCIO, the sRGB curve without a config) as 8-bit for PNG/JPEG/TIFF,
    linear for EXR; atomically (a temporary file, then rename)."""
    _matgraph.write_preview(image, _os.fspath(path))


def set_threads(n: int) -> None:
    """Caps the threads every matgraph call of this process uses (graphs, previews, renders: TBB, and
    OIIO's pool) at ``n``; 0 lifts the cap. A batch worker sharing a machine with others sets its share."""
    _matgraph.set_threads(n)


def threads() -> int:
    """The threads a matgraph call of this process may use now: the cap set by :func:`set_threads`, or the
    cores when there is none."""
    return int(_matgraph.threads())


#: The version of the C++ core ("matgraph X.Y.Z"), as ``matgraph --version`` prints it.
core_version: str = _matgraph.version


def load_plugins(path: str) -> None:
    """Loads node plug-ins (*.so) from ':'-separated folders (as MATGRAPH_PLUGIN_PATH does at import)."""
    _matgraph.load_plugins(path)


def load_material(path: PathLike) -> Material:
    """Reads a material folder: the same as :meth:`Material.load`."""
    return Material.load(_os.fspath(path))


def _import_python_node_modules() -> None:
    """Imports the modules named in MATGRAPH_PYTHON_NODES (':'-separated) so their @node types exist."""
    for module in filter(None, _os.environ.get("MATGRAPH_PYTHON_NODES", "").split(":")):
        try:
            _importlib.import_module(module)
        except Exception as e:  # noqa: BLE001 - an optional convenience must not break the import
            _warnings.warn(f"MATGRAPH_PYTHON_NODES: cannot import '{module}': {e}", RuntimeWarning, stacklevel=2)


for _e in _matgraph.plugin_errors:
    _warnings.warn(f"MATGRAPH_PLUGIN_PATH: {_e}", RuntimeWarning, stacklevel=2)

__all__ = ["Error", "GraphError", "ParameterError", "ValidationError", "NodeError", "NodeIOError", "IOError",
           "ArrayTypeError", "CancelledError", "Graph", "Node", "Output", "Material", "MaterialMaps", "MAP_NAMES",
           "NodeInfo", "ParamInfo", "PortInfo", "node", "node_info", "nodes", "run_node", "preview_sheet",
           "object_preview", "render", "load_scene", "merge_parts", "write_preview", "set_threads", "threads",
           "Scene", "Film", "core_version", "load_plugins", "load_material", "__version__"]

def _native_thread_count() -> int:
    """The threads of this process, Python's and native ones alike; -1 where the system does not say."""
    return len(_os.listdir("/proc/self/task")) if _os.path.isdir("/proc/self/task") else -1


#: The native threads of this process once matgraph and what it imports have loaded (some of their libraries
#: start idle threads as they load), so that matgraph.batch can tell whether anything has started threads
#: since, a Python node module imported below included (then it does not fork the process).
_NATIVE_THREADS_AT_IMPORT = _native_thread_count()

_import_python_node_modules()
