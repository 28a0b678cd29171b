# Merges the shards of render-shards.yaml into /work/render.exr (+ render.json). Apply it
# once `kubectl wait --for=condition=complete job/mlt-shards` returns.
apiVersion: batch/v1
kind: Job
metadata:
  name: mlt-merge
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: debian:bookworm-slim
          workingDir: /work
          command: ["/bin/sh", "-c", "./mlt merge parts/shard-*.exr -o render.exr --stats render.json"]
          volumeMounts:
            - { name: work, mountPath: /work }
      volumes:
        - name: work
          persistentVolumeClaim: { claimName: mlt-work }
