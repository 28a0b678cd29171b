#!/bin/bash
# One task of a Slurm job array: renders shard $SLURM_ARRAY_TASK_ID of $N with `mlt render
# --shard env/N` into parts/shard-I.exr (a partial film) and parts/shard-I.json (its stats).
# Submit with ./submit.sh, which sets --array=0-(N-1) and queues merge.sbatch after the array.
#
# Every task needs, in the submission directory on a filesystem all nodes share:
#   ./mlt            the binary (cargo build --release; target/release/mlt)
#   the scene folder (scene.pbrt and every file it references), if SCENE is set;
#                    without SCENE the built-in scene (scenes/builtin) is rendered.
#
# Faults. The render writes a checkpoint, parts/checkpoint-I.exr, every $CHECKPOINT_EVERY
# seconds (default 300) and when it gets SIGTERM (pre-emption, scancel, the time limit: Slurm
# sends SIGTERM, then SIGKILL KillWait seconds later); a task that finds a checkpoint resumes
# from it. parts/shard-I.exr appears only when the shard is complete. A pre-empted task is
# requeued by Slurm (--requeue); a task that ends without its shard for any other reason
# (killed, cancelled, failed, node lost) is submitted again by merge.sbatch.
#SBATCH --job-name=mlt-shards
#SBATCH --array=0-3
#SBATCH --cpus-per-task=2
#SBATCH --output=mlt-shard-%a.log
#SBATCH --open-mode=append
#SBATCH --requeue
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:-.}"
N=${N:-4}                                   # the number of shards: the --array size
I=${SLURM_ARRAY_TASK_ID:?not a job array task: submit with ./submit.sh}
SCENE=${SCENE:-}                            # e.g. scenes/cornell-box/scene.pbrt
MLT_ARGS=${MLT_ARGS:---integrator bdpt --spp 64 --seed 1}
CHECKPOINT_EVERY=${CHECKPOINT_EVERY:-300}
mkdir -p parts/tmp
checkpoint=parts/checkpoint-$I.exr
resume=()
[ -f "$checkpoint" ] && resume=(--resume "$checkpoint")
requeued=${SLURM_RESTART_COUNT:-0}
echo "shard $I/$N: job ${SLURM_JOB_ID:-?} on $(hostname) at $(date '+%F %T')${resume[*]:+, resuming from $checkpoint}$([ "$requeued" -gt 0 ] && echo ", requeued $requeued time(s)")"

# SIGTERM reaches mlt and this shell together: the shell stays to see mlt write its
# checkpoint and exit (mlt stops at the first SIGTERM and aborts at a second one).
trap 'echo "shard $I: SIGTERM at $(date +%T): mlt writes its checkpoint and stops"' TERM
# Shards of one render must share the scene, MLT_ARGS (integrator, spp, seed, resolution...)
# and the mlt binary version: `mlt merge` checks it.
# shellcheck disable=SC2086
./mlt render ${SCENE:+"$SCENE"} $MLT_ARGS \
    --threads "${SLURM_CPUS_PER_TASK:-1}" \
    --shard "env/$N" \
    --checkpoint "$checkpoint" --checkpoint-every "$CHECKPOINT_EVERY" ${resume[@]+"${resume[@]}"} \
    -o "parts/tmp/shard-$I.exr" \
    --stats "parts/tmp/shard-$I.json" &
pid=$!
status=
while [ -z "$status" ]; do
    # `wait` returns early (status > 128) when the trapped SIGTERM arrives; mlt goes on.
    if wait "$pid"; then status=0; else
        rc=$?
        if [ "$rc" -le 128 ] || ! kill -0 "$pid" 2>/dev/null; then status=$rc; fi
    fi
done
if [ "$status" -ne 0 ]; then
    echo "shard $I: mlt exited with status $status"
    exit "$status"
fi
if grep -q '"interrupted": true' "parts/tmp/shard-$I.json"; then
    echo "shard $I: interrupted; $checkpoint is kept and the next start resumes from it"
    exit 75
fi
mv -f "parts/tmp/shard-$I.json" "parts/shard-$I.json"
mv -f "parts/tmp/shard-$I.exr" "parts/shard-$I.exr"
rm -f "$checkpoint"
echo "shard $I/$N: done at $(date +%T)"
