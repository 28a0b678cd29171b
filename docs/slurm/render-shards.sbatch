#!/bin/bash
# One task of a Slurm job array: renders shard $SLURM_ARRAY_TASK_ID of $N with `mlt render
# --shard env/N` into parts/shard-I.exr (a partial film) and parts/shard-I.json (its stats).
# Submit with ./submit.sh (which sets --array=0-(N-1) and queues the merge after it).
#
# Every task needs, in the submission directory on a filesystem all nodes share:
#   ./mlt            the binary (cargo build --release; target/release/mlt)
#   the scene folder (scene.pbrt and every file it references), if SCENE is set;
#                    without SCENE the built-in Cornell box is rendered.
#SBATCH --job-name=mlt-shards
#SBATCH --array=0-3
#SBATCH --cpus-per-task=2
#SBATCH --output=mlt-shard-%a.log
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:-.}"
N=${N:-4}                                   # the number of shards: the --array size
SCENE=${SCENE:-}                            # e.g. scenes/cornell-box/scene.pbrt
MLT_ARGS=${MLT_ARGS:---integrator bdpt --spp 64 --seed 1}
mkdir -p parts
# Shards of one render must share the scene, MLT_ARGS (integrator, spp, seed, resolution...)
# and the mlt binary version: `mlt merge` checks it.
# shellcheck disable=SC2086
./mlt render ${SCENE:+"$SCENE"} $MLT_ARGS \
    --threads "${SLURM_CPUS_PER_TASK:-1}" \
    --shard "env/$N" \
    -o "parts/shard-${SLURM_ARRAY_TASK_ID}.exr" \
    --stats "parts/shard-${SLURM_ARRAY_TASK_ID}.json" -q
