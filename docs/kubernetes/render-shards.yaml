# An Indexed Job: N pods, pod I renders shard I of N (`--shard env/N` reads
# JOB_COMPLETION_INDEX) into /work/parts/shard-I.exr. Needs /work/mlt (the binary, built on
# Debian 12 / glibc ≤ 2.36 for this image) and, if a scene file is named, its folder under
# /work. Keep `completions`, `parallelism` and the N in `--shard env/N` equal.
apiVersion: batch/v1
kind: Job
metadata:
  name: mlt-shards
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 4
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: debian:bookworm-slim
          workingDir: /work
          command: ["/bin/sh", "-c"]
          args:
            - >-
              mkdir -p parts &&
              ./mlt render --integrator bdpt --spp 64 --seed 1
              --threads 2 --shard env/4
              -o parts/shard-$JOB_COMPLETION_INDEX.exr
              --stats parts/shard-$JOB_COMPLETION_INDEX.json -q
          # To render a scene of your own, add its path after `render`, e.g.
          # `./mlt render scenes/my-scene/scene.pbrt ...`, and copy the folder to /work/scenes.
          resources:
            requests: { cpu: "2", memory: 1Gi }
          volumeMounts:
            - { name: work, mountPath: /work }
      volumes:
        - name: work
          persistentVolumeClaim: { claimName: mlt-work }
