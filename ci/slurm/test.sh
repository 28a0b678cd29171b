#!/bin/bash
# The Slurm recipe of docs/slurm/, run unchanged on a real one-node Slurm cluster
# (ci/slurm/cluster.sh): renders of a shared scene in 4 shards, with faults, merged and compared
# with the unsharded render of the same seed.
#
#   ci/slurm/test.sh            (as root; .ci/run runs it after the cargo tests)
#
# MLT=path/to/mlt (default target/release/mlt, built if missing), MLT_SHARED_DIR (default
# ../shared). Skipped, saying why, when Slurm is not installed, when not root, or when the
# shared scenes are absent. Ends with a line "N passed, M failed".
#
# What is checked:
#  - BDPT in 4 shards (1024 spp each, so that a fast machine does not finish a shard before the
#    faults land), while shard 1 is pre-empted (a job of the higher-priority partition
#    needs the node: Slurm sends SIGTERM and requeues it) after its first checkpoint, and
#    shard 2 is killed with `scancel --signal=KILL`: the merged image equals the unsharded
#    render to 1e-4 per pixel (relative); the pre-empted shard wrote its checkpoint and its
#    next start resumed from it (its stats' "resumed"); the killed shard was submitted again by
#    the merge job.
#  - `mlt merge` in merge.sbatch refuses a missing shard and a duplicated one, naming them.
#  - MLT in 4 shards, one of them interrupted with SIGTERM alone (`scancel --full
#    --signal=TERM`, as a job's own signal handler or a time limit's --signal gives it): the
#    merged image equals the unsharded render to 1e-4 per pixel (docs/distributed.md).
#  - The cluster is torn down (on failure too).
set -uo pipefail
t_start=$(date +%s.%N)
repo=$(cd "$(dirname "$0")/../.." && pwd)
here=$repo/ci/slurm
shared=${MLT_SHARED_DIR:-$repo/../shared}
scene_dir=$shared/scenes/cornell-box

skip() {
    echo "skipped: Slurm recipe test: $*"
    echo "0 passed, 0 failed, 1 skipped"
    exit 0
}
export PATH=$PATH:/usr/sbin:/sbin
for tool in munged slurmctld slurmd sbatch; do
    command -v "$tool" >/dev/null 2>&1 || skip "$tool not found (apt-get install slurm-wlm munge)"
done
[ "$(id -u)" -eq 0 ] || skip "the one-node cluster runs as root"
[ -f "$scene_dir/scene.pbrt" ] || skip "no shared scenes at $shared (set MLT_SHARED_DIR)"
command -v python3 >/dev/null 2>&1 || skip "python3 is needed to compare the images"
MLT=${MLT:-$repo/target/release/mlt}
if [ ! -x "$MLT" ]; then
    (cd "$repo" && nice -n 10 cargo build --release -q) || { echo "cannot build mlt"; echo "0 passed, 1 failed"; exit 1; }
fi

passed=0 failed=0
ok() { echo "ok: $*"; passed=$((passed + 1)); }
bad() { echo "FAILED: $*"; failed=$((failed + 1)); }
check() { # check DESCRIPTION COMMAND...
    local what=$1; shift
    if "$@"; then ok "$what"; else bad "$what"; fi
}

D=$(mktemp -d /tmp/mlt-slurm-test.XXXXXX)
ref='' sub=''
cleanup() {
    # The reference render and submit.sh --wait, if a failure left them running.
    for p in $ref $sub; do kill "$p" 2>/dev/null; done
    "$here/cluster.sh" stop "$D/cluster" || true
    if [ "${KEEP:-0}" = 1 ]; then echo "kept $D"; else rm -rf "$D"; fi
}
trap cleanup EXIT
trap 'echo "interrupted"; exit 130' INT TERM

if ! "$here/cluster.sh" start "$D/cluster"; then
    echo "FAILED: the one-node Slurm cluster did not start"
    echo "0 passed, 1 failed"
    exit 1
fi
# shellcheck disable=SC1091
. "$D/cluster/env"

# The largest per-pixel relative difference of two PFM images (as Image::max_relative_difference).
max_rel_diff() {
    python3 - "$1" "$2" <<'PY'
import struct, sys
def pfm(path):
    with open(path, 'rb') as f:
        kind = f.readline().strip()
        w, h = map(int, f.readline().split())
        scale = float(f.readline())
        n = w * h * (3 if kind == b'PF' else 1)
        return (w, h), struct.unpack(('<' if scale < 0 else '>') + 'f' * n, f.read(4 * n))
(sa, a), (sb, b) = pfm(sys.argv[1]), pfm(sys.argv[2])
assert sa == sb, f'sizes differ: {sa} vs {sb}'
worst = 0.0
for x, y in zip(a, b):
    d = abs(x - y)
    if d != d: worst = float('inf'); break
    if d > 0: worst = max(worst, d / max(abs(y), 1.1754943508222875e-38))
print(f'{worst:.3g}')
PY
}
lt() { python3 -c "import sys; sys.exit(0 if float('$1') < float('$2') else 1)"; }

# A work directory as docs/distributed.md says: the binary, the scene folder, the recipe.
workdir() {
    mkdir -p "$1" && cd "$1" || exit 1
    cp "$MLT" ./mlt
    mkdir -p scenes && cp -r "$scene_dir" scenes/
    cp "$repo"/docs/slurm/* .
}
# The state of job (or array task) $1, empty once Slurm has forgotten it.
state() { scontrol show job "$1" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | head -1; }
# wait_for SECONDS DESCRIPTION COMMAND...: polls COMMAND every 0.2 s.
wait_for() {
    local limit=$1 what=$2; shift 2
    local end=$(($(date +%s) + limit))
    until "$@"; do
        if [ "$(date +%s)" -ge "$end" ]; then echo "timed out after ${limit} s waiting for $what"; return 1; fi
        sleep 0.2
    done
}
array_job() { sed -n 's/^render array job \([0-9]*\).*/\1/p' submit.log 2>/dev/null | head -1; }
submitted() { test -n "$(array_job)"; }
running() { test "$(state "$1")" = RUNNING; }
# Per-shard field of a stats JSON: json FILE EXPRESSION (python, on `s`).
json() { python3 -c "import json,sys; s=json.load(open('$1')); print($2)"; }
starts() { grep -c "^shard $1/4: job" "mlt-shard-$1.log"; }

SCENE=scenes/cornell-box/scene.pbrt
export SCENE CHECKPOINT_EVERY=0.5

# ---------------------------------------------------------------- BDPT, pre-emption and a kill
echo "== BDPT in 4 shards: shard 1 pre-empted, shard 2 killed"
workdir "$D/bdpt"
# 1024 spp a shard: long enough (seconds, also on a fast idle machine) for the pre-emption and
# the kill to land while the shards run. At 128 spp a shard finished in 1.6 s on CI, before
# Slurm acted on the urgent job.
export MLT_ARGS="--integrator bdpt --spp 4096 --resolution 32x32 --seed 7"
export OUT=render.pfm
# shellcheck disable=SC2086
./mlt render "$SCENE" $MLT_ARGS --threads 2 -o full.pfm -q &
ref=$!
./submit.sh --wait 4 >submit.log 2>&1 &
sub=$!
wait_for 30 "the array job" submitted || true
jid=$(array_job)
echo "array job $jid"
# Pre-emption: once shard 1 has written a checkpoint, a job of partition "urgent" takes the node.
if wait_for 120 "shard 1's first checkpoint" test -f parts/checkpoint-1.exr; then
    t1=$(state "${jid}_1")
    sbatch -p urgent --exclusive -J urgent --output=/dev/null --wrap 'sleep 1' >/dev/null
    wait_for 60 "shard 1 requeued" grep -q "shard 1: SIGTERM" mlt-shard-1.log
    echo "shard 1 was $t1 with a checkpoint; pre-empted"
fi
# The kill: shard 2 once its script runs.
if wait_for 120 "shard 2 running" grep -q "^shard 2/4: job" mlt-shard-2.log 2>/dev/null; then
    scancel --signal=KILL "${jid}_2"
    echo "scancel --signal=KILL ${jid}_2"
fi
wait "$ref"
wait "$sub"
sub_status=$?
cat submit.log
check "BDPT: submit.sh --wait ends with the merged image" test "$sub_status" -eq 0 -a -f render.pfm
if [ -f render.pfm ]; then
    d=$(max_rel_diff render.pfm full.pfm)
    echo "BDPT merged vs unsharded: max relative difference per pixel $d"
    check "BDPT: merged image = unsharded render (max rel. diff $d < 1e-4)" lt "$d" 1e-4
else
    bad "BDPT: no merged image"
fi
echo "-- shard 1 (pre-empted):"; cat mlt-shard-1.log
resumed_spp=$(json parts/shard-1.json "(s.get('resumed') or {}).get('spp') or 0" 2>/dev/null || echo 0)
check "BDPT: pre-empted shard 1 wrote its checkpoint, was requeued by Slurm and resumed from it ($resumed_spp of 1024 spp resumed)" \
    test "$(starts 1)" -ge 2 -a "$resumed_spp" -gt 0 -a "$resumed_spp" -lt 1024
echo "-- shard 2 (killed):"; cat mlt-shard-2.log
resumed2=$(json parts/shard-2.json "(s.get('resumed') or {}).get('spp') or 0" 2>/dev/null || echo 0)
echo "(shard 2's second start resumed $resumed2 spp: scancel sends SIGTERM, and SIGKILL KillWait seconds later)"
echo "-- merge:"; cat mlt-merge.log
check "BDPT: killed shard 2 was submitted again by the merge job and finished" \
    grep -q "shard(s) 2 of 4 did not finish" mlt-merge.log
check "BDPT: the merge's stats count 4 shards and 4096 spp" \
    test "$(json render.json "s['shards'], s['spp']")" = "4 4096"

# ---------------------------------------------------------------- the merge refuses bad sets
echo "== merge.sbatch with a missing shard, then with a duplicated one"
mv parts/shard-2.exr shard-2.exr.away
N=4 RETRIES=0 OUT=again.pfm sbatch --wait --output=merge-missing.log merge.sbatch >/dev/null 2>&1
st=$?
cat merge-missing.log
check "merge refuses a missing shard (job status $st, 'missing shard 2/4')" \
    test "$st" -ne 0 -a ! -f again.pfm -a "$(grep -c 'missing shard 2/4' merge-missing.log)" -ge 1
mv shard-2.exr.away parts/shard-2.exr
cp parts/shard-1.exr parts/shard-1-copy.exr
N=4 RETRIES=0 OUT=again.pfm sbatch --wait --output=merge-duplicate.log merge.sbatch >/dev/null 2>&1
st=$?
cat merge-duplicate.log
check "merge refuses a duplicated shard (job status $st, 'shard 1/4 given twice')" \
    test "$st" -ne 0 -a ! -f again.pfm -a "$(grep -c 'shard 1/4 given twice' merge-duplicate.log)" -ge 1
rm parts/shard-1-copy.exr

# ---------------------------------------------------------------- MLT, SIGTERM alone
echo "== MLT in 4 shards: shard 3 gets SIGTERM alone (not requeued: the merge job submits it again)"
workdir "$D/mlt"
export MLT_ARGS="--integrator mlt --mpp 16384 --resolution 32x32 --bootstrap 20000 --chains 64 --seed 7"
# shellcheck disable=SC2086
./mlt render "$SCENE" $MLT_ARGS --threads 2 -o full.pfm -q &
ref=$!
./submit.sh --wait 4 >submit.log 2>&1 &
sub=$!
wait_for 30 "the array job" submitted || true
jid=$(array_job)
echo "array job $jid"
# A Metropolis checkpoint is written between the chains' rounds of 2^20 mutations: this shard
# (4.2 M mutations) writes its first one after a quarter of its chains' work.
if wait_for 120 "shard 3's first checkpoint" test -f parts/checkpoint-3.exr; then
    scancel --full --signal=TERM "${jid}_3"
    echo "scancel --full --signal=TERM ${jid}_3"
fi
wait "$ref"
wait "$sub"
sub_status=$?
cat submit.log
echo "-- shard 3 (SIGTERM):"; cat mlt-shard-3.log
echo "-- merge:"; cat mlt-merge.log
check "MLT: submit.sh --wait ends with the merged image" test "$sub_status" -eq 0 -a -f render.pfm
if [ -f render.pfm ]; then
    d=$(max_rel_diff render.pfm full.pfm)
    echo "MLT merged vs unsharded: max relative difference per pixel $d"
    check "MLT: merged image = unsharded render (max rel. diff $d < 1e-4)" lt "$d" 1e-4
else
    bad "MLT: no merged image"
fi
resumed=$(json parts/shard-3.json "(s.get('resumed') or {}).get('samples') or 0" 2>/dev/null || echo 0)
resumed_m=$(json parts/shard-3.json "(s.get('resumed') or {}).get('mutations') or 0" 2>/dev/null || echo 0)
check "MLT: shard 3 stopped on SIGTERM with a checkpoint, was submitted again by the merge job and resumed ($resumed samples, of them $resumed_m mutations)" \
    test "$(starts 3)" -ge 2 -a "$resumed" -gt 0 -a "$(grep -c 'shard(s) 3 of 4 did not finish' mlt-merge.log)" -ge 1

# ---------------------------------------------------------------- teardown
cd "$D" || exit 1
pids=$(cat "$D"/cluster/*.pid 2>/dev/null)
"$here/cluster.sh" stop "$D/cluster"
alive=0
for p in $pids; do kill -0 "$p" 2>/dev/null && alive=1; done
check "the cluster is torn down (munged, slurmctld, slurmd stopped)" test "$alive" -eq 0

echo "wall time $(python3 -c "print(round($(date +%s.%N) - $t_start, 1))") s"
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
