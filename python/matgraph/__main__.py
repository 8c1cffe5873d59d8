"""``python3 -m matgraph``: the command-line tool, from Python.

Every subcommand and option is the CLI's (``python3 -m matgraph --help`` prints its help): the arguments go to
the ``matgraph`` binary built or installed with this package. One addition: ``run GRAPH.json`` on a graph that
uses Python node types (its "python_nodes" block) runs in this interpreter after importing the modules named
by MATGRAPH_PYTHON_NODES (':'-separated), because the binary cannot run Python nodes.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from typing import List, Optional


def cli_path() -> Optional[str]:
    """The matgraph binary: $MATGRAPH_CLI, the one built or installed with this package, or one on PATH."""
    env = os.environ.get("MATGRAPH_CLI")
    if env:
        return env
    try:
        from ._paths import CLI
        if os.access(CLI, os.X_OK):
            return CLI
    except ImportError:
        pass
    return shutil.which("matgraph")


def _python_nodes(graph_file: str) -> dict:
    try:
        with open(graph_file, encoding="utf-8") as f:
            doc = json.load(f)
        block = doc.get("python_nodes", {}) if isinstance(doc, dict) else {}
        return block if isinstance(block, dict) else {}
    except (OSError, ValueError):
        return {}


def run_in_python(args: List[str]) -> int:
    """`run GRAPH [-o DIR] [--set node.param=value ...]` for graphs with Python nodes."""
    import importlib

    import matgraph as mg
    graph_file, out_dir, sets = args[0], None, []
    i = 1
    while i < len(args):
        if args[i] in ("-o", "--output") and i + 1 < len(args):
            out_dir = args[i + 1]
            i += 2
        elif args[i] == "--set" and i + 1 < len(args):
            sets.append(args[i + 1])
            i += 2
        else:
            print(f"matgraph run: option '{args[i]}' is not supported for graphs with Python nodes", file=sys.stderr)
            return 2
    for module in filter(None, os.environ.get("MATGRAPH_PYTHON_NODES", "").split(":")):
        try:
            importlib.import_module(module)
        except Exception as e:  # noqa: BLE001 - reported, then the run fails
            print(f"matgraph run: MATGRAPH_PYTHON_NODES: cannot import '{module}': {e}", file=sys.stderr)
            return 1
    missing = {t: m for t, m in _python_nodes(graph_file).items() if t not in mg.nodes()}
    if missing:
        for t, m in missing.items():
            print(f"matgraph run: {graph_file}: node type '{t}' is a Python node defined in module '{m}'; "
                  f"set MATGRAPH_PYTHON_NODES={m} (with the module on PYTHONPATH)", file=sys.stderr)
        return 1
    try:
        g = mg.Graph.load(graph_file)
        for s in sets:
            target, _, value = s.partition("=")
            node, _, param = target.rpartition(".")
            g[node][param] = json.loads(value) if value[:1] in "[{-0123456789tfn" else value
        out = g.evaluate()
        if out_dir:
            os.makedirs(out_dir, exist_ok=True)
            for name, ref in g.outputs.items():
                value = out[ref]
                if hasattr(value, "shape"):
                    mg.run_node("save_image", {"image": value}, {"file": os.path.join(out_dir, name + ".exr"),
                                                                  "kind": "data", "bits": "float"})
                elif isinstance(value, mg.Material):
                    value.save(os.path.join(out_dir, name + ".material"))
        for ref, value in out.items():
            print(f"{ref}: {getattr(value, 'shape', value)}")
        return 0
    except mg.Error as e:
        print(f"matgraph run: {e}", file=sys.stderr)
        return 1


def main(argv: Optional[List[str]] = None) -> int:
    """Runs the CLI with ``argv`` (default: sys.argv[1:]) and returns its exit code."""
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) >= 2 and args[0] == "run" and not args[1].startswith("-") and _python_nodes(args[1]):
        return run_in_python(args[1:])
    cli = cli_path()
    if cli is None:
        print("matgraph: the command-line tool was not found (set MATGRAPH_CLI)", file=sys.stderr)
        return 1
    try:
        return subprocess.call([cli] + args)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
