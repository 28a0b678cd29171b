#!/bin/bash
# Runs when every task of the shard array has ended, whatever their exit status
# (submit.sh: --dependency=afterany). Shards that left no parts/shard-I.exr (killed, cancelled,
# failed) are submitted again as a new array with a new merge job after it, at most RETRIES
# times (default 2); each resumes from its checkpoint if it wrote one. Otherwise `mlt merge`
# sums parts/shard-*.exr into $OUT (default render.exr) and its statistics ($OUT with .json);
# it refuses a missing, duplicated or foreign shard, naming it, and this job then fails.
#
# To merge by hand (no resubmission): N=4 RETRIES=0 sbatch merge.sbatch
#SBATCH --job-name=mlt-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=mlt-merge.log
#SBATCH --open-mode=append
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:-.}"
N=${N:?set N, the number of shards}
OUT=${OUT:-render.exr}
RETRIES=${RETRIES:-2}
ROUND=${ROUND:-0}                      # how many times shards were submitted again
MLT_SLURM_DIR=${MLT_SLURM_DIR:-.}      # where render-shards.sbatch and merge.sbatch are
echo "merge: job ${SLURM_JOB_ID:-?} at $(date '+%F %T'), $N shards, retry round $ROUND of $RETRIES"

missing=()
for ((i = 0; i < N; i++)); do
    [ -f "parts/shard-$i.exr" ] || missing+=("$i")
done
if [ ${#missing[@]} -gt 0 ] && [ "$ROUND" -lt "$RETRIES" ]; then
    list=$(IFS=,; echo "${missing[*]}")
    jid=$(sbatch --parsable --array="$list" --export="ALL,N=$N" "$MLT_SLURM_DIR/render-shards.sbatch")
    mid=$(sbatch --parsable --dependency="afterany:${jid%%;*}" \
        --export="ALL,N=$N,ROUND=$((ROUND + 1))" "$MLT_SLURM_DIR/merge.sbatch")
    echo "$mid" >parts/merge-job          # submit.sh --wait follows this file
    echo "merge: shard(s) $list of $N did not finish: submitted again as array job $jid, merged by job $mid"
    exit 0
fi

shopt -s nullglob
parts=(parts/shard-*.exr)
if [ ${#parts[@]} -eq 0 ]; then
    echo "merge: no shard finished (see mlt-shard-*.log)" >&2
    exit 1
fi
[ ${#missing[@]} -eq 0 ] || echo "merge: shard(s) ${missing[*]} still missing after $RETRIES retries" >&2
./mlt merge "${parts[@]}" -o "$OUT" --stats "${OUT%.*}.json"
echo "merge: wrote $OUT at $(date +%T)"
