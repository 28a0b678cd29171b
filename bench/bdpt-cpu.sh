#!/bin/bash
# BDPT CPU time of two `mlt` binaries at issue 4's settings (the pbrt-v3 comparison), for a
# machine shared with other jobs: user+sys CPU (`/usr/bin/time`) rather than wall time, the two
# binaries alternating, the minimum of REPS runs each, and the CPU of loading the scene (a 4×4,
# 1 spp render) subtracted. Also says whether the two images are bit-identical.
#
#   bench/bdpt-cpu.sh BASE_BIN NEW_BIN [REPS=2] [THREADS=2] [SCALE=1]
#
# SCALE divides the sample counts (cornell-box 32, veach-ajar 8, veach-bidir 16 spp) for quick
# checks. Scenes from MLT_SHARED_DIR or ../shared; SCENES="cornell-box veach-ajar veach-bidir".
set -euo pipefail
B=$1; NEW=$2; REPS=${3:-2}; TH=${4:-2}; SCALE=${5:-1}
S=${MLT_SHARED_DIR:-$(dirname "$0")/../../shared}/scenes
T=$(mktemp -d)
declare -A ARGS
ARGS[cornell-box]="--spp $((32 / SCALE)) --resolution 256x256 --max-depth 5"
ARGS[veach-ajar]="--spp $((8 / SCALE > 0 ? 8 / SCALE : 1)) --resolution 320x180"
ARGS[veach-bidir]="--spp $((16 / SCALE)) --resolution 256x256"
cpu() { python3 -c "u,s=open('$1').read().split();print(float(u)+float(s))"; }
for sc in ${SCENES:-cornell-box veach-ajar veach-bidir}; do
  bc=999; nc=999
  for _ in $(seq "$REPS"); do
    for which in b n; do
      bin=$B; [ $which = n ] && bin=$NEW
      # shellcheck disable=SC2086
      /usr/bin/time -o "$T/time" -f "%U %S" "$bin" render "$S/$sc/scene.pbrt" --integrator bdpt ${ARGS[$sc]} \
        --threads "$TH" -o "$T/$which.pfm" -q
      c=$(cpu "$T/time")
      if [ $which = b ]; then bc=$(python3 -c "print(min($bc,$c))"); else nc=$(python3 -c "print(min($nc,$c))"); fi
    done
  done
  for which in b n; do
    bin=$B; [ $which = n ] && bin=$NEW
    /usr/bin/time -o "$T/time" -f "%U %S" "$bin" render "$S/$sc/scene.pbrt" --integrator bdpt --spp 1 \
      --resolution 4x4 --threads 1 -o "$T/x.pfm" -q
    if [ $which = b ]; then bl=$(cpu "$T/time"); else nl=$(cpu "$T/time"); fi
  done
  same=$(cmp -s "$T/b.pfm" "$T/n.pfm" && echo identical || echo different)
  python3 -c "b=$bc-$bl; n=$nc-$nl; print(f'$sc: CPU s (load subtracted) base {b:.2f} new {n:.2f} ratio {b/n:.3f}; load base {$bl:.2f} new {$nl:.2f}; images $same; load average $(cut -d' ' -f1 /proc/loadavg)')"
done
rm -r "$T"
