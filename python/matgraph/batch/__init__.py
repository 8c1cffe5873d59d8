"""Batch mode: a folder of photos or a manifest -> a material library (and previews, renders) on Dask.

``python3 -m matgraph.batch SOURCE -o OUT ...`` on the command line, :func:`run` from Python. The work of one
item lives in :mod:`matgraph.batch.item` (shared with the Slurm array-job script, samples/slurm/); the Dask
side in :mod:`matgraph.batch.engine`; reading and checking manifests in :mod:`matgraph.batch.manifest`.
See docs/scale.md.
"""
from .engine import BatchError, find_default_flow, run, run_one, summary_line
from .item import ItemError, Settings
from .manifest import Item, ManifestError, load_items

__all__ = ["run", "run_one", "summary_line", "load_items", "find_default_flow", "Item", "Settings", "BatchError", "ItemError",
           "ManifestError"]
