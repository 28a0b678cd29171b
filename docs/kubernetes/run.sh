#!/bin/bash
# Renders the built-in scene (scenes/builtin) in 4 shards on Kubernetes and merges them:
#   ./run.sh PATH/TO/mlt [SCENE_FOLDER]
# (a scene folder is copied to /work/scenes/; name its scene file in render-shards.yaml).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
mlt=${1:?usage: run.sh PATH/TO/mlt [SCENE_FOLDER]}
kubectl apply -f "$here/storage.yaml"
kubectl wait --for=condition=Ready pod/mlt-files --timeout=300s
kubectl cp "$mlt" mlt-files:/work/mlt
kubectl exec mlt-files -- chmod +x /work/mlt
if [ -n "${2:-}" ]; then
  kubectl exec mlt-files -- mkdir -p /work/scenes
  kubectl cp "$2" "mlt-files:/work/scenes/$(basename "$2")"
fi
kubectl delete job mlt-shards mlt-merge --ignore-not-found
kubectl exec mlt-files -- rm -rf /work/parts
kubectl apply -f "$here/render-shards.yaml"
kubectl wait --for=condition=complete job/mlt-shards --timeout=24h
kubectl apply -f "$here/merge.yaml"
kubectl wait --for=condition=complete job/mlt-merge --timeout=1h
kubectl logs job/mlt-merge
kubectl cp mlt-files:/work/render.exr render.exr
kubectl cp mlt-files:/work/render.json render.json
echo "wrote render.exr, render.json"
