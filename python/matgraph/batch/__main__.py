"""``python3 -m matgraph.batch SOURCE -o OUT [options]``: exit 0 only when every item succeeded, 1 when an
item failed, 2 for a bad batch (nothing was started), 130 when interrupted."""
from __future__ import annotations

import argparse
import sys
from typing import List, Optional


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python3 -m matgraph.batch",
                                description="Makes a material library from a folder of photos or a manifest "
                                            "(JSON/CSV) on Dask distributed; skips what is already done.")
    p.add_argument("source", help="a folder of photos, or a manifest .json/.csv (name, photo(s), lights, set)")
    p.add_argument("-o", "--output", required=True, help="the output folder (NAME.material per item, report.json)")
    p.add_argument("--graph", help="creation flow graph (default: the built-in single-photo flow)")
    p.add_argument("--set", action="append", default=[], metavar="node.param=value",
                   help="parameter override for every item (the manifest's come after)")
    p.add_argument("--preview", action="store_true", help="also write NAME.sheet.png and NAME.object.png")
    p.add_argument("--render", metavar="SCENE.json", help="also render each material in this scene (NAME.exr/png)")
    p.add_argument("--spp", type=int, default=16, help="render samples per pixel (default 16)")
    p.add_argument("--tiles", type=int, default=1, help="split each render into this many tasks (merged exactly)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    g.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="a running Dask scheduler")
    p.add_argument("--retries", type=int, default=1, help="retries of a failing item (default 1)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--index", type=int, metavar="I",
                   help="run only item I (0-based) in this process, without Dask (Slurm array tasks)")
    p.add_argument("--threads", type=int, default=0,
                   help="matgraph threads per worker process (default: the cores over the local workers; "
                        "1 per worker of a --scheduler; with --index: every core)")
    p.add_argument("--count", action="store_true", help="print the number of items and exit (checks the manifest)")
    return p


def main(argv: Optional[List[str]] = None) -> int:
    args = parser().parse_args(argv)
    from . import BatchError, ManifestError, load_items, run, run_one, summary_line
    try:
        if args.count:
            print(len(load_items(args.source)))
            return 0
        if args.index is not None:
            entry = run_one(args.source, args.output, args.index, graph=args.graph, sets=args.set,
                            preview=args.preview, render=args.render, spp=args.spp, threads=args.threads)
            print(f"matgraph batch: {entry['name']}: {entry['status']}"
                  + (f": {entry['error']}" if entry["error"] else ""), file=sys.stderr)
            return 0 if entry["status"] in ("done", "skipped") else 1
        report = run(args.source, args.output, graph=args.graph, sets=args.set, preview=args.preview,
                     render=args.render, spp=args.spp, tiles=args.tiles, workers=args.workers,
                     scheduler=args.scheduler, retries=args.retries, progress=not args.no_progress,
                     threads=args.threads)
    except (ManifestError, BatchError) as e:
        print(f"matgraph batch: {e}", file=sys.stderr)
        return 2
    for e in report["items"]:
        if e["status"] == "failed":
            print(f"matgraph batch: {e['name']} failed after {e['attempts']} attempt(s): {e['error']}", file=sys.stderr)
    print(summary_line(report), file=sys.stderr)
    if report["interrupted"]:
        return 130
    return 0 if report["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
