#!/usr/bin/env bash
# Equal-time comparison of the integrators on the four shared scenes against their pbrt-v3
# references, with `mlt compare` (the README's results table and convergence plot).
#
# Usage: bench/compare.sh [SECONDS] [RUNS] [OUT]
#   SECONDS  wall-clock budget of every run (default 60)
#   RUNS     independent seeds per integrator (default 3)
#   OUT      output folder (default bench/out); one sub-folder per scene, each with the
#            images, relMSE maps, convergence.png and table.md / table.json
# Environment:
#   MLT_SHARED_DIR   the shared folder with scenes/ and references/ (default ../shared)
#   INTEGRATORS      comma-separated list (default path,bdpt,mlt,pssmlt,mmlt)
#   THREADS          worker threads (default 2, as the README's numbers)
#   BOOTSTRAP        bootstrap candidates of the Metropolis integrators (default 20000: at the
#                    default 100000 the bootstrap alone takes a sizeable part of a 60 s budget)
#
# Each reference is rendered at its own resolution (the file name's WxH); the film resolution
# is taken from the reference. Total time ≈ 4 scenes × integrators × RUNS × SECONDS.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_RUN="${1:-60}"
RUNS="${2:-3}"
OUT="${3:-bench/out}"
SHARED="${MLT_SHARED_DIR:-../shared}"
INTEGRATORS="${INTEGRATORS:-path,bdpt,mlt,pssmlt,mmlt}"
THREADS="${THREADS:-2}"
BOOTSTRAP="${BOOTSTRAP:-20000}"
if [ ! -d "$SHARED/scenes" ] || [ ! -d "$SHARED/references" ]; then
    echo "shared scenes/references not found in $SHARED (set MLT_SHARED_DIR)" >&2
    exit 1
fi
cargo build --release -p mlt-cli
MLT="${CARGO_TARGET_DIR:-target}/release/mlt"
for ref in "$SHARED"/references/*.pfm; do
    name="$(basename "$ref" .pfm)"      # e.g. veach-ajar-320x180
    scene="${name%-*}"                   # veach-ajar
    file="$SHARED/scenes/$scene/scene.pbrt"
    [ -f "$file" ] || { echo "skipping $name: $file not found" >&2; continue; }
    echo "== $scene ($name): $INTEGRATORS, $SECONDS_PER_RUN s x $RUNS runs, $THREADS threads"
    "$MLT" compare "$file" --reference "$ref" --integrators "$INTEGRATORS" \
        --time "$SECONDS_PER_RUN" --runs "$RUNS" --threads "$THREADS" \
        --bootstrap "$BOOTSTRAP" -o "$OUT/$scene"
    cat "$OUT/$scene/table.md"
done
