#!/bin/bash
# Renders in N shards on Slurm and merges them: ./submit.sh [N]   (default 4)
# Run it from the directory holding ./mlt (and the scene folder if SCENE is set); SCENE,
# MLT_ARGS and OUT are passed on to the jobs.
set -euo pipefail
N=${1:-4}
here=$(cd "$(dirname "$0")" && pwd)
jid=$(sbatch --parsable --array="0-$((N - 1))" --export="ALL,N=$N" "$here/render-shards.sbatch")
echo "render array job $jid ($N shards)"
sbatch --dependency="afterok:${jid%%;*}" --export=ALL "$here/merge.sbatch"
