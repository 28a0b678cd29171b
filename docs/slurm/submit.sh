#!/bin/bash
# Renders in N shards on Slurm and merges them:  ./submit.sh [--wait] [N]   (default 4)
#
# Run it from the directory holding ./mlt (and the scene folder if SCENE is set), on a
# filesystem every node shares. SCENE, MLT_ARGS, OUT, CHECKPOINT_EVERY and RETRIES are passed
# on to the jobs (see render-shards.sbatch and merge.sbatch). Submits the array of shards and
# the merge job after it (which may submit unfinished shards again and a merge after them);
# parts/merge-job names the current merge job. With --wait, returns when the last merge job
# has ended: status 0 if it wrote OUT, else 1 with the end of mlt-merge.log.
set -euo pipefail
wait_end=0
if [ "${1:-}" = --wait ]; then wait_end=1; shift; fi
N=${1:-4}
OUT=${OUT:-render.exr}
here=$(cd "$(dirname "$0")" && pwd)
[[ "$N" =~ ^[1-9][0-9]*$ ]] || { echo "submit.sh: N must be a positive number, not '$N'" >&2; exit 2; }
[ -x ./mlt ] || { echo "submit.sh: no ./mlt in $(pwd) (copy target/release/mlt here)" >&2; exit 1; }
if compgen -G "parts/*.exr" >/dev/null || [ -e "$OUT" ]; then
    echo "submit.sh: $(pwd) holds an earlier render (parts/*.exr or $OUT): remove them (rm -r parts $OUT) or submit from another directory" >&2
    exit 1
fi
mkdir -p parts
jid=$(sbatch --parsable --array="0-$((N - 1))" --export="ALL,N=$N,MLT_SLURM_DIR=$here" "$here/render-shards.sbatch")
echo "render array job $jid ($N shards)"
mid=$(sbatch --parsable --dependency="afterany:${jid%%;*}" --export="ALL,N=$N,MLT_SLURM_DIR=$here" "$here/merge.sbatch")
echo "$mid" >parts/merge-job
echo "merge job $mid"
[ "$wait_end" -eq 1 ] || exit 0

# The state of job $1 (empty once Slurm has forgotten it).
state() { scontrol show job "$1" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | head -1; }
while :; do
    mid=$(cat parts/merge-job)
    case $(state "$mid") in
        PENDING | RUNNING | CONFIGURING | COMPLETING | SUSPENDED | REQUEUED | RESIZING | "REQUEUE_"*)
            sleep 2; continue ;;
    esac
    # Ended; a merge that submitted shards again has named its successor first.
    [ "$mid" = "$(cat parts/merge-job)" ] && break
done
end=$(state "$mid")
if [ -f "$OUT" ] && { [ "$end" = COMPLETED ] || [ -z "$end" ]; }; then
    echo "done: $OUT (merge job $mid)"
    exit 0
fi
echo "submit.sh: merge job $mid ended (${end:-forgotten by Slurm}) without $OUT; mlt-merge.log ends:" >&2
tail -n 5 mlt-merge.log >&2 || true
exit 1
