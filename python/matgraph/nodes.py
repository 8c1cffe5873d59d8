"""Node declarations as Python objects (:func:`nodes`) and Python-defined node types (:func:`node`)."""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Mapping, Optional, Tuple, TypeVar, Union

from . import _matgraph
from .errors import GraphError


@dataclass(frozen=True)
class PortInfo:
    """One input or output of a node type."""

    name: str
    type: str
    doc: str = ""
    optional: bool = False
    list: bool = False  #: a list input: any number of connections, in order


@dataclass(frozen=True)
class ParamInfo:
    """One parameter of a node type, from its declaration: kind, default, range or choices, doc."""

    name: str
    type: str
    default: Any
    min: Optional[float] = None
    max: Optional[float] = None
    choices: Tuple[str, ...] = ()
    doc: str = ""
    connectable_as: str = ""  #: the port type a connection to this parameter must have


@dataclass(frozen=True)
class NodeInfo:
    """The declaration of one node type."""

    type: str
    category: str
    doc: str
    inputs: Dict[str, PortInfo] = field(default_factory=dict)
    params: Dict[str, ParamInfo] = field(default_factory=dict)
    outputs: Dict[str, PortInfo] = field(default_factory=dict)
    python: bool = False  #: defined in Python with :func:`node`
    graph_file: str = ""  #: for a sub-graph type ("graph:FILE"), the graph file that defines it


def _port_info(p: Mapping[str, Any]) -> PortInfo:
    return PortInfo(p["name"], p["type"], p.get("doc", ""), bool(p.get("optional", False)), bool(p.get("list", False)))


def _param_info(p: Mapping[str, Any]) -> ParamInfo:
    return ParamInfo(p["name"], p["type"], p.get("default"), p.get("min"), p.get("max"), tuple(p.get("choices", ())),
                     p.get("doc", ""), p.get("connectable_as", ""))


def node_info(d: Mapping[str, Any]) -> NodeInfo:
    """A :class:`NodeInfo` from a declaration as the C++ side writes it (declaration_to_json)."""
    return NodeInfo(type=d["type"], category=d.get("category", ""), doc=d.get("doc", ""),
                    inputs={p["name"]: _port_info(p) for p in d["inputs"]},
                    outputs={p["name"]: _port_info(p) for p in d["outputs"]},
                    params={p["name"]: _param_info(p) for p in d["params"]},
                    python=bool(_matgraph.is_python_node(d["type"])), graph_file=d.get("graph_file", ""))


def nodes() -> Dict[str, NodeInfo]:
    """Every registered node type by name (C++ nodes, plug-ins and Python nodes), sorted by name. Sub-graph
    types ("graph:FILE") belong to the graph that uses them: see :meth:`Graph.type_info`."""
    return {d["type"]: node_info(d) for d in _matgraph.declarations()}


#: Python node types registered in this session: type -> the module that defines it (saved into graph files).
python_node_modules: Dict[str, str] = {}

PortSpec = Union[str, Tuple[str, str], Tuple[str, str, bool], Tuple[str, str, bool, bool]]
ParamSpec = Union[Tuple[Any, ...], Mapping[str, Any], float, int, bool, str]
F = TypeVar("F", bound=Callable[..., Any])


def _port(name: str, spec: PortSpec, outputs: bool) -> Tuple[Any, ...]:
    if isinstance(spec, str):
        t, doc, optional, is_list = spec, "", False, False
    elif isinstance(spec, tuple) and 1 <= len(spec) <= (3 if outputs else 4) and \
            all(isinstance(x, (str, bool)) for x in spec):
        t = spec[0]
        doc = str(spec[1]) if len(spec) > 1 else ""
        optional = bool(spec[2]) if len(spec) > 2 else False
        is_list = bool(spec[3]) if len(spec) > 3 else False
    else:
        raise GraphError(f"node: port '{name}': expects 'type', ('type', 'doc'), ('type', 'doc', optional) or, "
                         f"for an input, ('type', 'doc', optional, list)")
    if not isinstance(t, str):
        raise GraphError(f"node: port '{name}': the type is a string such as 'image'")
    return (name, t, doc) if outputs else (name, t, doc, optional, is_list)


def _param(name: str, spec: ParamSpec) -> Dict[str, Any]:
    """Normalises a parameter spec: (default, min, max, doc) for numbers, (default, doc), (default, choices,
    doc) for an enum, a bare default, or a dict with type/default/min/max/choices/doc."""
    if isinstance(spec, Mapping):
        d = dict(spec)
        if "default" not in d:
            raise GraphError(f"node: parameter '{name}': a dict spec needs 'default'")
    else:
        items = spec if isinstance(spec, tuple) else (spec,)
        d = {"default": items[0]}
        rest = list(items[1:])
        if rest and isinstance(rest[0], (list, tuple)):
            d["choices"] = list(rest.pop(0))
        if len(rest) >= 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in rest[:2]):
            d["min"], d["max"] = rest[0], rest[1]
            rest = rest[2:]
        if rest:
            d["doc"] = str(rest[0])
    default = d["default"]
    if "type" not in d:
        if isinstance(default, bool):
            d["type"] = "bool"
        elif isinstance(default, int):
            d["type"] = "int"
        elif isinstance(default, float):
            d["type"] = "float"
        elif isinstance(default, str):
            d["type"] = "enum" if "choices" in d else "string"
        else:
            raise GraphError(f"node: parameter '{name}': give 'type' for a default of type {type(default).__name__}")
    d.setdefault("doc", "")
    d.setdefault("choices", [])
    d.setdefault("min", None)
    d.setdefault("max", None)
    d["name"] = name
    if d["type"] == "float" and isinstance(default, int) and not isinstance(default, bool):
        d["default"] = float(default)
    return d


def node(type: str, *, inputs: Optional[Mapping[str, PortSpec]] = None,
         params: Optional[Mapping[str, ParamSpec]] = None, outputs: Optional[Mapping[str, PortSpec]] = None,
         doc: str = "", category: str = "python") -> Callable[[F], F]:
    """Declares a node type whose kernel is the decorated function.

    The function is called with every input (an array for images, ``None`` for an unconnected optional input,
    a list of values for a list input, declared ``("image", "doc", True, True)``)
    and every parameter as keyword arguments, and returns a dict of outputs (or the value of the only
    output). It runs inside the evaluator like any node: the GIL is taken only around the call, results are
    cached, and an exception becomes the node's :class:`NodeError` with the traceback in its message.

    ``params`` maps names to ``(default, min, max, doc)`` for numbers, ``(default, doc)``, ``(default,
    [choices], doc)`` for an enum, or a dict with ``type``, ``default``, ``min``, ``max``, ``choices``, ``doc``.
    Declaring the same type again with the same ports re-binds it to the new function (handy in notebooks).
    """
    ins = [_port(k, v, False) for k, v in (inputs or {}).items()]
    outs = [_port(k, v, True) for k, v in (outputs or {}).items()]
    ps = [_param(k, v) for k, v in (params or {}).items()]
    signature = json.dumps({"inputs": ins, "outputs": outs, "params": ps, "doc": doc, "category": category},
                           sort_keys=True, default=str)

    def register(fn: F) -> F:
        if not callable(fn):
            raise GraphError(f"node: '{type}' decorates {fn!r}, which is not callable")
        _matgraph.register_python_node(type, category, doc or (fn.__doc__ or "").strip().split("\n")[0], ins, ps,
                                       outs, fn, signature)
        python_node_modules[type] = getattr(fn, "__module__", "") or ""
        return fn

    return register


__all__ = ["PortInfo", "ParamInfo", "NodeInfo", "nodes", "node", "node_info", "python_node_modules"]
