#!/usr/bin/env bash
# The references of crates/render/tests/mlt_classes.rs: each class scene at 32×24 (the scenes'
# own box filter of radius ½), maxdepth 8, rendered by BDPT in 4 independent runs of 8192 samples
# per pixel (seeds 9001–9004), so that the test sees their spread. About 20 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/../../.."
cargo build --release -q
for s in tiny-area mirrored spot point sun; do
  for k in 1 2 3 4; do
    target/release/mlt render "scenes/caustics/$s.pbrt" --integrator bdpt --resolution 32x24 --max-depth 8 \
      --spp 8192 --threads 2 --seed $((9000 + k)) -o "scenes/caustics/reference/$s-32x24-d8-$k.pfm" --quiet
  done
done
