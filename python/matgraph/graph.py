"""Graphs built and evaluated from Python: :class:`Graph`, its :class:`Node` handles and :class:`Output` refs."""
from __future__ import annotations

import contextlib
import json
import os
import tempfile
from typing import Any, Callable, Dict, Iterable, Iterator, List, Optional, Sequence, Union

import numpy as np

from . import _matgraph
from .errors import GraphError, ParameterError, ValidationError
from .nodes import NodeInfo, node_info, nodes, python_node_modules

PathLike = Union[str, "os.PathLike[str]"]
ProgressCallback = Callable[[int, int, str], Any]


class Output:
    """A reference to one output of a node, ``node.port``; what ``n.normal`` gives and connections take."""

    __slots__ = ("node", "port")

    def __init__(self, node: str, port: str) -> None:
        self.node = node
        self.port = port

    def __str__(self) -> str:
        return f"{self.node}.{self.port}"

    def __repr__(self) -> str:
        return f"<matgraph.Output {self.node}.{self.port}>"

    def __eq__(self, other: object) -> bool:
        return str(self) == str(other) if isinstance(other, (Output, str)) else NotImplemented

    def __hash__(self) -> int:
        return hash(str(self))


Source = Union[Output, "Node", str]


def _ref(src: Source) -> str:
    if isinstance(src, Output):
        return str(src)
    if isinstance(src, Node):
        outs = list(src.info.outputs)
        if len(outs) != 1:
            raise GraphError(f"node '{src.id}' has outputs {outs}: name one, e.g. {src.id}.{outs[0]}")
        return f"{src.id}.{outs[0]}"
    if isinstance(src, str):
        return src
    raise GraphError(f"expects an output (node.port), got {type(src).__name__}")


_decl_cache: Dict[str, NodeInfo] = {}


def _info(type_name: str) -> NodeInfo:
    info = _decl_cache.get(type_name)
    if info is None:
        _decl_cache.clear()
        _decl_cache.update(nodes())
        info = _decl_cache.get(type_name)
        if info is None:
            raise GraphError(f"unknown node type '{type_name}'")
    return info


class Node:
    """A handle on one node of a :class:`Graph`.

    Outputs are attributes (``n.normal`` is an :class:`Output`); assigning an output to an input or
    parameter connects it (``n.height = h.height``), assigning a value sets a parameter
    (``n.depth = 0.05``, or ``n["depth"] = 0.05``), assigning a numpy array to an image input feeds it in,
    and assigning ``None`` to an input disconnects it. ``del n["depth"]`` resets a parameter to its default.
    """

    __slots__ = ("_graph", "_id")

    def __init__(self, graph: "Graph", node_id: str) -> None:
        object.__setattr__(self, "_graph", graph)
        object.__setattr__(self, "_id", node_id)

    @property
    def id(self) -> str:
        """The node's id in its graph."""
        return self._id

    @property
    def type(self) -> str:
        """The node's type name."""
        return str(self._graph._core.node_type(self._id))

    @property
    def graph(self) -> "Graph":
        """The graph this node belongs to."""
        return self._graph

    @property
    def info(self) -> NodeInfo:
        """The declaration of this node's type (for a sub-graph node, its graph file's interface)."""
        return self._graph.type_info(self.type)

    @property
    def params(self) -> Dict[str, Any]:
        """The parameters set explicitly on this node (the rest take their declared defaults)."""
        return dict(self._graph._core.node_params(self._id))

    @property
    def inputs(self) -> Dict[str, Union[str, List[str]]]:
        """Connected inputs and parameters: port -> 'node.port', or a list of them for a list input."""
        return dict(self._graph._core.node_inputs(self._id))

    def output(self, port: str) -> Output:
        """The output ``port`` as an :class:`Output` (for ports whose names clash with attributes)."""
        if port not in self.info.outputs:
            raise GraphError(f"node '{self._id}' ({self.type}) has no output '{port}'")
        return Output(self._id, port)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        info = self.info
        if name in info.outputs:
            return Output(self._id, name)
        if name in info.params or name in info.inputs:
            src = self.inputs.get(name)
            if isinstance(src, list):
                return [Output(*s.rsplit(".", 1)) for s in src]
            if src is not None:
                return Output(*src.rsplit(".", 1))  # a connected input or parameter: its source
            return self._graph._core.get_param(self._id, name) if name in info.params else None
        raise AttributeError(f"node '{self._id}' ({info.type}) has no output, parameter or input '{name}'")

    def __setattr__(self, name: str, value: Any) -> None:
        self._graph._assign(self, name, value)

    def __getitem__(self, param: str) -> Any:
        return self._graph._core.get_param(self._id, param)

    def __setitem__(self, param: str, value: Any) -> None:
        self._graph._assign(self, param, value)

    def __delitem__(self, param: str) -> None:
        self._graph._core.reset_param(self._id, param)

    def __dir__(self) -> List[str]:
        info = self.info
        return sorted(set(list(info.outputs) + list(info.params) + list(info.inputs) + ["id", "type", "graph", "info",
                                                                                       "params", "inputs", "output"]))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Node) and other._graph is self._graph and other._id == self._id

    def __hash__(self) -> int:
        return hash((id(self._graph), self._id))

    def __repr__(self) -> str:
        return f"<matgraph.Node {self._id} ({self.type})>"


class Graph:
    """A node graph with its result cache and undo history.

    ``Graph()`` is empty; :meth:`load` reads a graph file. Evaluation reruns only the nodes whose inputs or
    parameters changed since the last call.
    """

    def __init__(self) -> None:
        self._core = _matgraph.Graph()
        self._types: Dict[str, NodeInfo] = {}

    @classmethod
    def _wrap(cls, core: Any) -> "Graph":
        g = cls.__new__(cls)
        g._core = core
        g._types = {}
        return g

    @classmethod
    def load(cls, path: PathLike) -> "Graph":
        """Reads a graph file; relative paths in it resolve against its folder."""
        return cls._wrap(_matgraph.Graph.load(os.fspath(path)))

    @classmethod
    def from_json(cls, text: str, base_dir: PathLike = ".") -> "Graph":
        """Parses graph JSON text; ``base_dir`` resolves relative paths."""
        return cls._wrap(_matgraph.Graph.from_json(text, os.fspath(base_dir)))

    # ---- building ---------------------------------------------------------------------------------------
    def add(self, type: str, id: Optional[str] = None, /, **values: Any) -> Node:
        """Adds a node of ``type`` (an id is made up when none is given). Keyword arguments set parameters,
        connect outputs (``height=h.height``) or feed arrays into image inputs. Returns its :class:`Node`."""
        info = self.type_info(type)
        params = {k: v for k, v in values.items() if not self._is_link(info, k, v)}
        with self._group():
            node = Node(self, self._core.add(type, id or "", params))
            for k, v in values.items():
                if k not in params:
                    self._assign(node, k, v)
        return node

    def add_array(self, id: str, array: np.ndarray) -> Node:
        """Adds an array (h, w[, c]) as a graph input: a node whose output ``image`` is the array (float32
        C-contiguous arrays are not copied; do not modify them in place afterwards). Adding to an existing
        array node replaces its array and keeps its connections."""
        return Node(self, self._core.add_array(id, array))

    def connect(self, source: Source, node: Union[Node, str], port: str, index: int = -1) -> None:
        """Connects ``source`` (an :class:`Output` or 'node.port') to input or parameter ``port``; the
        source's type must match and no cycle may result (GraphError otherwise, the graph unchanged). A list
        input gets the source appended (or inserted at ``index``); anything else is replaced."""
        self._core.connect(_ref(source), self._id(node), port, index)

    def disconnect(self, node: Union[Node, str], port: str, index: int = -1) -> None:
        """Disconnects input or parameter ``port`` of ``node`` (for a list input: element ``index``, or all)."""
        self._core.disconnect(self._id(node), port, index)

    def remove(self, node: Union[Node, str]) -> None:
        """Removes a node and every connection to it."""
        self._core.remove(self._id(node))

    def rename(self, node: Union[Node, str], new_id: str) -> Node:
        """Renames a node; connections and graph outputs follow. Returns the new handle."""
        self._core.rename(self._id(node), new_id)
        return Node(self, new_id)

    def set_output(self, name: str, source: Source) -> None:
        """Names an output of the graph (what ``evaluate()`` with no arguments and the CLI's ``run`` write)."""
        self._core.set_output(name, _ref(source))

    def set_from_string(self, assignment: str) -> None:
        """Applies ``"node.param=value"`` as the command line's ``--set`` does: the value is parsed per the
        parameter's declaration ("2", "true", "1,0.5,0", an enum name). Raises GraphError for an unknown node,
        ParameterError for an unknown parameter or a value that does not parse."""
        self._core.set_from_string(assignment)

    def undo(self) -> List[str]:
        """Undoes the last edit (GraphError when there is none); returns the nodes whose results it changes."""
        return list(self._core.undo())

    def redo(self) -> List[str]:
        """Redoes the last undone edit (GraphError when there is none)."""
        return list(self._core.redo())

    @property
    def can_undo(self) -> bool:
        """True when there is an edit to undo."""
        return bool(self._core.can_undo)

    @property
    def can_redo(self) -> bool:
        """True when there is an undone edit to redo."""
        return bool(self._core.can_redo)

    # ---- queries ----------------------------------------------------------------------------------------
    def type_info(self, type: str) -> NodeInfo:
        """The declaration of node type ``type`` as this graph sees it: a registered type, or a sub-graph
        type "graph:FILE" (FILE relative to the graph's folder)."""
        if not type.startswith("graph:"):
            return _info(type)
        info = self._types.get(type)
        if info is None:
            info = self._types[type] = node_info(self._core.decl(type))
        return info

    def downstream(self, node: Union[Node, str]) -> List[str]:
        """The ids of the nodes that consume ``node``'s outputs, transitively."""
        return list(self._core.downstream(self._id(node)))

    def node(self, node_id: str) -> Node:
        """The handle of node ``node_id`` (GraphError when there is none)."""
        if node_id not in self._core.node_ids():
            raise GraphError(f"no node '{node_id}'")
        return Node(self, node_id)

    __getitem__ = node

    def __contains__(self, node_id: object) -> bool:
        return isinstance(node_id, str) and node_id in self._core.node_ids()

    def __iter__(self) -> Iterator[Node]:
        return iter(self.nodes)

    def __len__(self) -> int:
        return len(self._core.node_ids())

    @property
    def nodes(self) -> List[Node]:
        """Every node, sorted by id."""
        return [Node(self, i) for i in self._core.node_ids()]

    @property
    def outputs(self) -> Dict[str, str]:
        """The graph's named outputs: name -> 'node.port'."""
        return dict(self._core.outputs())

    @property
    def report(self) -> Dict[str, Any]:
        """The last evaluation: kernel calls, cache hits, seconds, and per node id, type, seconds, error."""
        return dict(self._core.report)

    def validate(self) -> List[str]:
        """Every problem in the graph, one sentence each (empty = valid)."""
        return list(self._core.validate())

    def check(self) -> None:
        """Raises :class:`ValidationError` listing every problem, if there is any."""
        problems = self.validate()
        if problems:
            raise ValidationError("\n".join(problems), problems)

    # ---- evaluation -------------------------------------------------------------------------------------
    def evaluate(self, outputs: Union[None, Source, Sequence[Source]] = None, *,
                 progress: Optional[ProgressCallback] = None, cancel: Any = None,
                 threads: int = 0) -> Dict[str, Any]:
        """Computes ``outputs`` (Outputs or 'node.port'; default: the graph's named outputs) and returns each
        once, keyed 'node.port'; images are read-only float32 (h, w, c) arrays.

        ``progress(done, total, label)`` is called on this thread as nodes finish; ``cancel`` is anything
        with ``is_set()`` (a threading.Event); Ctrl-C cancels too. ``threads`` 0 = all cores.
        Raises ValidationError (every problem), NodeError (node, port), CancelledError.
        """
        if outputs is None:
            wanted: List[str] = []
        elif isinstance(outputs, (Output, Node, str)):
            wanted = [_ref(outputs)]
        else:
            wanted = [_ref(o) for o in outputs]
        return dict(self._core.evaluate(wanted, threads, progress, cancel))

    def clear_cache(self) -> None:
        """Forgets every cached result (the next evaluation runs every node)."""
        self._core.clear_cache()

    # ---- files ------------------------------------------------------------------------------------------
    def to_json(self) -> str:
        """The graph file text. Python node types used are listed under "python_nodes" (type -> module)."""
        doc = json.loads(self._core.to_json())
        used = {n.type for n in self.nodes}
        py_nodes = {t: m for t, m in python_node_modules.items() if t in used}
        if py_nodes:
            doc["python_nodes"] = py_nodes
        return json.dumps(doc, indent=2)

    def save(self, path: PathLike) -> None:
        """Writes the graph file atomically (a temporary file, then rename). Parameter paths are kept as
        given: relative ones stay relative to the graph's folder."""
        path = os.fspath(path)
        if not any(n.type in python_node_modules for n in self.nodes):
            self._core.save(path)  # the editor's writer
            return
        text = self.to_json()
        folder = os.path.dirname(os.path.abspath(path))
        try:
            fd, tmp = tempfile.mkstemp(prefix=".matgraph-", suffix=".json", dir=folder)
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text + "\n")
            os.replace(tmp, path)
        except OSError as e:
            from .errors import IOError as MgIOError
            raise MgIOError(f"save: cannot write '{path}': {e.strerror or e}") from e

    # ---- internals --------------------------------------------------------------------------------------
    @staticmethod
    def _id(node: Union[Node, str]) -> str:
        return node.id if isinstance(node, Node) else node

    @contextlib.contextmanager
    def _group(self) -> Iterator[None]:
        """Edits inside the block are one undo step, and none of them lands when one fails."""
        self._core.begin_group()
        ok = False
        try:
            yield
            ok = True
        finally:
            self._core.end_group(ok)

    @staticmethod
    def _is_link(info: NodeInfo, name: str, value: Any) -> bool:
        if isinstance(value, (Output, Node)):
            return True
        if name in info.inputs:
            return value is None or isinstance(value, (np.ndarray, str, list, tuple))
        return False

    def _feed(self, node: Node, name: str, value: Any, suffix: str = "") -> str:
        """The 'node.port' that feeds ``value`` (an output, a 'node.port' string or an array) to an input."""
        if isinstance(value, (Output, Node)):
            return _ref(value)
        if isinstance(value, np.ndarray):
            return f"{self.add_array(f'{node.id}_{name}{suffix}', value).id}.image"
        if isinstance(value, str) and "." in value:
            return value
        raise GraphError(f"node '{node.id}': input '{name}' takes an output (node.port) or an array, "
                         f"got {type(value).__name__}")

    def _assign(self, node: Node, name: str, value: Any) -> None:
        info = node.info
        connected = name in node.inputs
        if name in info.inputs:
            port = info.inputs[name]
            with self._group():
                if connected:
                    self._core.disconnect(node.id, name, -1)
                if value is None:
                    return
                items = list(value) if port.list and isinstance(value, (list, tuple)) else [value]
                if isinstance(value, (list, tuple)) and not port.list:
                    raise GraphError(f"node '{node.id}': input '{name}' takes one connection, not a list")
                for k, item in enumerate(items):
                    self._core.connect(self._feed(node, name, item, f"_{k}" if port.list else ""), node.id, name, -1)
        elif name in info.params:
            textual = info.params[name].type in ("string", "enum", "path")
            if isinstance(value, (Output, Node)) or (isinstance(value, str) and not textual and "." in value):
                self._core.connect(_ref(value), node.id, name, -1)  # the parameter follows that output
            elif value is None:
                with self._group():
                    if connected:
                        self._core.disconnect(node.id, name, -1)
                    self._core.reset_param(node.id, name)
            elif connected:
                with self._group():  # a value replaces the connection
                    self._core.disconnect(node.id, name, -1)
                    self._core.set_param(node.id, name, value)
            else:
                self._core.set_param(node.id, name, value)
        else:
            raise ParameterError(f"node '{node.id}' ({info.type}) has no input or parameter '{name}'")

    def __repr__(self) -> str:
        return f"<matgraph.Graph {len(self)} nodes>"


__all__ = ["Graph", "Node", "Output"]
