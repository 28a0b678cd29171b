#!/bin/bash
# Merges the partial films of render-shards.sbatch into one image ($OUT, default render.exr)
# and its statistics ($OUT with .json). `mlt merge` refuses a missing, duplicated or foreign
# shard, naming it.
#SBATCH --job-name=mlt-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=mlt-merge.log
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:-.}"
OUT=${OUT:-render.exr}
./mlt merge parts/shard-*.exr -o "$OUT" --stats "${OUT%.*}.json"
