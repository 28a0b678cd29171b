#!/bin/bash
# Usage: bench/shard-overhead.sh INTEGRATOR MPP (from the checkout) — wall time of 1 × full (2 threads) vs 4 × quarter shards
# (1 thread each, 2 at a time) + merge, on the shared Cornell box at 256×256, max depth 8.
# MLT=path/to/mlt (default target/release/mlt), SCENE=... (default ../shared's Cornell box).
set -e
M=$(realpath "${MLT:-target/release/mlt}")
S=$(realpath "${SCENE:-../shared/scenes/cornell-box/scene.pbrt}")
I=$1; MPP=$2; D=${TMPDIR:-/tmp}/mlt-shard-overhead-$I; mkdir -p "$D"; cd "$D"
C="render $S --integrator $I --resolution 256x256 --max-depth 8 --mpp $MPP --seed 1 -q"
t() { date +%s.%N; }
for rep in 1 2; do
  a=$(t); $M $C --threads 2 -o full.exr --stats full.json; b=$(t)
  $M $C --threads 1 --shard 0/4 -o p0.exr --stats p0.json & $M $C --threads 1 --shard 1/4 -o p1.exr --stats p1.json; wait
  $M $C --threads 1 --shard 2/4 -o p2.exr --stats p2.json & $M $C --threads 1 --shard 3/4 -o p3.exr --stats p3.json; wait
  c=$(t); $M merge p0.exr p1.exr p2.exr p3.exr -o merged.exr --stats merged.json -q; d=$(t)
  echo "$I rep $rep: full $(echo "$b - $a" | bc) s; 4 shards (2 at a time) $(echo "$c - $b" | bc) s + merge $(echo "$d - $c" | bc) s; load $(cut -d' ' -f1 /proc/loadavg)"
done
python3 - <<PY
import json
f=json.load(open('full.json')); m=json.load(open('merged.json'))
k='$I'
print('full: elapsed', round(f['elapsed_seconds'],2), 'bootstrap', f[k].get('bootstrap_seconds'), 'b', f[k]['b'])
for i in range(4):
    p=json.load(open(f'p{i}.json')); print(f'shard {i}: elapsed', round(p['elapsed_seconds'],2), 'bootstrap', p[k].get('bootstrap_seconds'), 'chain_seconds', p[k].get('chain_seconds'))
print('merge_seconds', m['merge_seconds'])
PY
$M diff merged.exr full.exr | sed -n 2,5p
