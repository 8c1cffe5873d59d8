#!/bin/bash
# One matgraph batch item per Slurm array task, with the same item code, hash and skip logic as the Dask
# engine (python/matgraph/batch/item.py): a task whose item is already done (same hash) does nothing.
#
#   n=$(python3 -m matgraph.batch SOURCE -o OUT --count)        # checks the manifest, prints the item count
#   sbatch --array=0-$((n - 1))%200 samples/slurm/matgraph_array.sh SOURCE OUT [batch options...]
#
# SOURCE and OUT must be on a filesystem every node sees. Batch options are python3 -m matgraph.batch's
# (--graph, --set, --preview, --render SCENE --spp N); --tiles is ignored (a task renders its image whole,
# which is the same image). Each task writes OUT/.reports/NAME.json; failed tasks exit 1 (sacct shows them)
# and `sbatch --array=...` again reruns only what is missing.
#SBATCH --job-name=matgraph-batch
#SBATCH --cpus-per-task=4
#SBATCH --mem=4G
#SBATCH --time=00:30:00
#SBATCH --requeue
#SBATCH --output=matgraph-batch-%A_%a.log
set -euo pipefail
if [[ $# -lt 2 || -z "${SLURM_ARRAY_TASK_ID:-}" ]]; then
  echo "usage: sbatch --array=0-N samples/slurm/matgraph_array.sh SOURCE OUT [batch options]" >&2
  exit 2
fi
source_=$1 out=$2
shift 2
exec "${MATGRAPH_PYTHON:-/usr/bin/python3}" -m matgraph.batch "$source_" -o "$out" \
  --index "$SLURM_ARRAY_TASK_ID" --threads "${SLURM_CPUS_PER_TASK:-1}" "$@"
