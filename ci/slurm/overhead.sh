#!/bin/bash
# The cost of sharding on the one-node Slurm cluster: the docs/slurm recipe run as 1 shard (the
# whole render) and as 4 quarter shards, alternately, REPS times (default 2), for BDPT and MLT
# on the shared Cornell box at 256x256. Prints, per run, the wall time from ./submit.sh --wait
# to the merged image, the shards' summed and longest `mlt render` seconds, and the merge's.
#
#   ci/slurm/overhead.sh [REPS]      (as root; MLT=path/to/mlt, MLT_SHARED_DIR as for test.sh)
set -euo pipefail
reps=${1:-2}
repo=$(cd "$(dirname "$0")/../.." && pwd)
here=$repo/ci/slurm
shared=${MLT_SHARED_DIR:-$repo/../shared}
MLT=${MLT:-$repo/target/release/mlt}
D=$(mktemp -d /tmp/mlt-slurm-overhead.XXXXXX)
trap '"$here/cluster.sh" stop "$D/cluster"; rm -rf "$D"' EXIT
"$here/cluster.sh" start "$D/cluster"
# shellcheck disable=SC1091
. "$D/cluster/env"
export SCENE=scenes/cornell-box/scene.pbrt OUT=render.exr

run() { # run NAME N MLT_ARGS...
    local name=$1 n=$2; shift 2
    local w=$D/$name-$n
    rm -rf "$w"; mkdir -p "$w/scenes"; cd "$w"
    cp "$MLT" ./mlt; cp -r "$shared/scenes/cornell-box" scenes/; cp "$repo"/docs/slurm/* .
    local t0 t1
    t0=$(date +%s.%N)
    MLT_ARGS="$*" ./submit.sh --wait "$n" >submit.log
    t1=$(date +%s.%N)
    python3 - "$name" "$n" "$t0" "$t1" "$(cut -d' ' -f1 /proc/loadavg)" <<'PY'
import json, sys
name, n, t0, t1, load = sys.argv[1:]
s = json.load(open('render.json'))
print(f"{name:5} {n} shard(s): {float(t1) - float(t0):6.1f} s submit to image; "
      f"mlt render {s['elapsed_seconds']:6.1f} s summed, {s['elapsed_seconds_max']:5.1f} s longest; "
      f"merge {s['merge_seconds']:.2f} s; load {load}")
PY
    mv render.exr "$D/$name-$n.exr"
    cd "$D"
}

bdpt="--integrator bdpt --resolution 256x256 --spp 16 --seed 1"
mlt="--integrator mlt --resolution 256x256 --max-depth 8 --mpp 16 --seed 1"
for ((r = 1; r <= reps; r++)); do
    # shellcheck disable=SC2086
    { run bdpt 1 $bdpt; run bdpt 4 $bdpt; run mlt 1 $mlt; run mlt 4 $mlt; }
done
for name in bdpt mlt; do
    echo "$name: 4 shards vs 1: $("$MLT" diff "$D/$name-4.exr" "$D/$name-1.exr" | sed -n 2p)"
done
