"""The exceptions of matgraph: every failure of the library is an :class:`Error`.

The C++ side reports problems as values naming the file, node, port or parameter at fault; the extension
turns each into one of these classes, so a script can catch exactly what it can handle::

    Error
    ├── GraphError           a graph edit that cannot be made (unknown node, bad connection, undo with nothing)
    │   └── ParameterError   a parameter that does not exist or a value out of its range (also a ValueError)
    ├── ValidationError      a graph or material that is not valid: ``.messages`` lists every problem
    ├── NodeError            a node that failed while running: ``.node`` and ``.port`` name it
    │   └── NodeIOError      ... because of a file (also an :class:`IOError`)
    ├── IOError              a file that cannot be read or written (also an OSError)
    ├── ArrayTypeError       an array of the wrong kind or shape (also a TypeError)
    └── CancelledError       the call was cancelled by its cancel token
"""
from __future__ import annotations

import builtins
from typing import List, Optional, Sequence


class Error(Exception):
    """Base class of every matgraph exception."""


class GraphError(Error):
    """A graph edit or query that cannot be done (unknown node or port, bad connection, nothing to undo)."""


class ParameterError(GraphError, ValueError):
    """A parameter that the node does not declare, or a value of the wrong kind or out of range."""


class ValidationError(Error):
    """A graph or material that is not valid. ``messages`` holds every problem, one sentence each."""

    def __init__(self, message: str, messages: Optional[Sequence[str]] = None) -> None:
        super().__init__(message)
        #: Every problem found, each naming the node, port, parameter or map.
        self.messages: List[str] = list(messages) if messages is not None else [message]


class NodeError(Error):
    """A node that failed while running. ``node`` is its id, ``port`` the input, output or parameter
    the message names first ('' when it names none)."""

    def __init__(self, message: str, node: str = "", port: str = "") -> None:
        super().__init__(message)
        #: The failing node's id (the node type for run_node).
        self.node: str = node
        #: The port or parameter the error is about, or ''.
        self.port: str = port


class IOError(Error, builtins.OSError):  # noqa: A001 - the name the API documents
    """A file or folder that cannot be read or written; the message names it."""


class NodeIOError(NodeError, IOError):
    """A node that failed because of a file (a missing photo, an unwritable output)."""

    def __init__(self, message: str, node: str = "", port: str = "") -> None:
        NodeError.__init__(self, message, node, port)


class ArrayTypeError(Error, TypeError):
    """An array (or other value) of a kind matgraph does not take; the message names the parameter."""


class CancelledError(Error):
    """The call was cancelled through its cancel token."""


__all__ = ["Error", "GraphError", "ParameterError", "ValidationError", "NodeError", "NodeIOError", "IOError",
           "ArrayTypeError", "CancelledError"]
