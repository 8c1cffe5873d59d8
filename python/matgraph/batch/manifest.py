"""What a batch is made of: the items read from a folder of photos or a manifest, checked before any work.

A manifest is JSON or CSV, one item per entry/row:

- JSON: ``{"items": [{"name": "oak", "photo": "oak.jpg"}, {"name": "plate", "lights": "plate/lights.json",
  "set": {"material.depth": 0.03}}]}`` (a plain list of items works too). ``photo`` may be ``photos`` (a
  list); ``set`` is a dict ``{"node.param": value}`` or a list of ``"node.param=value"`` strings.
- CSV: a header with ``name`` and ``photo`` (several photos separated by ``;``), optional ``lights`` and
  ``set`` (``node.param=value`` overrides separated by ``;``).

Paths are relative to the manifest's folder. An item with a ``lights`` file (``matgraph ps``'s format) goes
through photometric stereo; its photos are the files the lights file names. A folder SOURCE makes one item
per image file, named after the file without its extension.
"""
from __future__ import annotations

import csv
import json
import os
import re
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence

PHOTO_EXTENSIONS = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".exr", ".bmp")
_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.+-]*$")


class ManifestError(ValueError):
    """A batch that cannot start: the message names the manifest, the item and what is wrong."""


@dataclass(frozen=True)
class Item:
    """One material to make: its name (the output is ``NAME.material``), photos, lights file, overrides."""

    name: str
    photos: Sequence[str]
    lights: Optional[str] = None
    sets: Sequence[str] = field(default_factory=tuple)  #: "node.param=value", applied after the batch's


def _set_strings(value: Any, where: str) -> List[str]:
    if value is None or value == "":
        return []
    if isinstance(value, dict):
        out = []
        for k, v in value.items():
            text = json.dumps(v) if not isinstance(v, str) else v
            out.append(f"{k}={text}")
        return out
    if isinstance(value, str):
        return [s.strip() for s in value.split(";") if s.strip()]
    if isinstance(value, list) and all(isinstance(s, str) for s in value):
        return list(value)
    raise ManifestError(f"{where}: 'set' must be a dict, a list of 'node.param=value' strings or a string")


def _lights_photos(lights: str, where: str) -> List[str]:
    try:
        with open(lights, encoding="utf-8") as f:
            doc = json.load(f)
        images = doc["images"]
        base = os.path.dirname(lights)
        return [os.path.join(base, im["file"]) for im in images]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ManifestError(f"{where}: cannot read the lights file '{lights}': {e}") from None


def _make_item(entry: Dict[str, Any], base: str, where: str) -> Item:
    if not isinstance(entry, dict):
        raise ManifestError(f"{where}: an item must be an object with 'name' and 'photo'")
    unknown = set(entry) - {"name", "photo", "photos", "lights", "set"}
    if unknown:
        raise ManifestError(f"{where}: unknown key(s) {sorted(unknown)} (known: name, photo, photos, lights, set)")
    name = str(entry.get("name") or "").strip()
    if not _NAME.match(name):
        raise ManifestError(f"{where}: item name '{name}' must be letters, digits, '_', '.', '+' or '-' "
                            "(it names the output folder)")
    where = f"{where} (item '{name}')"
    photos = entry.get("photos", entry.get("photo"))
    if isinstance(photos, str):
        photos = [p for p in photos.split(";") if p.strip()]
    photos = [os.path.join(base, p.strip()) for p in (photos or [])]
    lights = entry.get("lights") or None
    if lights:
        lights = os.path.join(base, str(lights).strip())
        if not os.path.isfile(lights):
            raise ManifestError(f"{where}: lights file '{lights}' does not exist")
        if not photos:
            photos = _lights_photos(lights, where)
    if not photos:
        raise ManifestError(f"{where}: no photo")
    if len(photos) > 1 and not lights:
        raise ManifestError(f"{where}: several photos need a lights file (photometric stereo)")
    for p in photos:
        if not os.path.isfile(p):
            raise ManifestError(f"{where}: photo '{p}' does not exist")
    return Item(name, tuple(os.path.abspath(p) for p in photos), os.path.abspath(lights) if lights else None,
                tuple(_set_strings(entry.get("set"), where)))


def _read_json(path: str) -> List[Dict[str, Any]]:
    try:
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
    except (OSError, ValueError) as e:
        raise ManifestError(f"manifest '{path}': {e}") from None
    items = doc.get("items") if isinstance(doc, dict) else doc
    if not isinstance(items, list):
        raise ManifestError(f"manifest '{path}': expected a list of items or {{\"items\": [...]}}")
    return items


def _read_csv(path: str) -> List[Dict[str, Any]]:
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except (OSError, csv.Error, UnicodeDecodeError) as e:
        raise ManifestError(f"manifest '{path}': {e}") from None
    if rows and ("name" not in rows[0] or not ({"photo", "photos", "lights"} & set(rows[0]))):
        raise ManifestError(f"manifest '{path}': the header needs 'name' and 'photo' (or 'lights') columns")
    return [{k: v for k, v in row.items() if k and v not in (None, "")} for row in rows]


def load_items(source: str) -> List[Item]:
    """The items of a folder of photos or a JSON/CSV manifest. Raises ManifestError (missing photo or lights
    file, bad or duplicate name, unreadable manifest, no items)."""
    source = os.fspath(source)
    if os.path.isdir(source):
        files = sorted(f for f in os.listdir(source)
                       if f.lower().endswith(PHOTO_EXTENSIONS) and os.path.isfile(os.path.join(source, f)))
        entries = [{"name": os.path.splitext(f)[0], "photo": f} for f in files]
        base, label = source, f"folder '{source}'"
    elif os.path.isfile(source):
        base, label = os.path.dirname(os.path.abspath(source)), f"manifest '{source}'"
        entries = _read_csv(source) if source.lower().endswith(".csv") else _read_json(source)
    else:
        raise ManifestError(f"'{source}' is neither a folder of photos nor a manifest file")
    items: List[Item] = []
    seen: Dict[str, int] = {}
    for i, entry in enumerate(entries):
        item = _make_item(entry, base, f"{label}, entry {i + 1}")
        if item.name in seen:
            raise ManifestError(f"{label}: duplicate item name '{item.name}' (entries {seen[item.name]} and {i + 1})")
        seen[item.name] = i + 1
        items.append(item)
    if not items:
        raise ManifestError(f"{label}: no items (photos: {', '.join(PHOTO_EXTENSIONS)})")
    return items
