"""matgraph.Material and its ``maps`` mapping (``m.maps["diffuse"] = arr``)."""
from __future__ import annotations

from typing import Any, Iterator, List, MutableMapping

from . import _matgraph
from .errors import ArrayTypeError

Material = _matgraph.Material

#: The single maps of a material, by name; "specular" is the list of specular maps, "specular_K" one of them.
MAP_NAMES = ("height", "diffuse", "specular_mask", "fresnel", "index", "rotation")


class MaterialMaps(MutableMapping[str, Any]):
    """The maps of a :class:`Material` by name: "height", "diffuse", "specular_mask", "fresnel", "index",
    "rotation", "specular" (the list) and "specular_0", "specular_1", ... (one specular map). Values are
    read-only float32 arrays (h, w, c) or constants (lists of floats); assigning sets the map."""

    def __init__(self, material: Any) -> None:
        self._m = material

    def _spec_index(self, key: str) -> int:
        try:
            return int(key[len("specular_"):])
        except ValueError:
            raise KeyError(key) from None

    def __getitem__(self, key: str) -> Any:
        if key in MAP_NAMES or key == "specular":
            return getattr(self._m, key)
        if key.startswith("specular_") and key != "specular_mask":
            k = self._spec_index(key)
            spec = self._m.specular
            if 0 <= k < len(spec):
                return spec[k]
        raise KeyError(key)

    def __setitem__(self, key: str, value: Any) -> None:
        if key in MAP_NAMES or key == "specular":
            setattr(self._m, key, value)
            return
        if key.startswith("specular_"):
            k = self._spec_index(key)
            spec: List[Any] = list(self._m.specular)
            if k == len(spec):
                spec.append(value)
            elif 0 <= k < len(spec):
                spec[k] = value
            else:
                raise ArrayTypeError(f"maps['{key}']: there are {len(spec)} specular maps; add them in order")
            self._m.specular = spec
            return
        raise KeyError(f"'{key}' is not a map of a material (maps: {', '.join(self._keys())})")

    def __delitem__(self, key: str) -> None:
        if key == "index":
            self._m.index = None
        elif key.startswith("specular_") and key != "specular_mask":
            k = self._spec_index(key)
            spec = list(self._m.specular)
            if not 0 <= k < len(spec):
                raise KeyError(key)
            del spec[k]
            self._m.specular = spec
        else:
            raise KeyError(f"maps['{key}'] cannot be removed (only 'index' and specular maps can)")

    def _keys(self) -> List[str]:
        keys = [k for k in MAP_NAMES if k != "index" or self._m.index != []]
        keys += [f"specular_{k}" for k in range(len(self._m.specular))]
        return keys

    def __iter__(self) -> Iterator[str]:
        return iter(self._keys())

    def __len__(self) -> int:
        return len(self._keys())

    def __repr__(self) -> str:
        return f"<matgraph.MaterialMaps {self._keys()}>"


def _maps(self: Any) -> MaterialMaps:
    """The maps by name (a mutable mapping): ``m.maps["diffuse"] = arr``."""
    return MaterialMaps(self)


Material.maps = property(_maps)

__all__ = ["Material", "MaterialMaps", "MAP_NAMES"]
