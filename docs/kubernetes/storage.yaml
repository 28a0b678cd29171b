# A volume shared by the shard pods (the binary, the scene, the partial films, the result) and a
# helper pod to copy files in and out with `kubectl cp`. On a multi-node cluster the claim
# needs a ReadWriteMany storage class (NFS, CephFS, EFS, Filestore...); on a single-node
# cluster (kind, minikube, k3s) ReadWriteOnce works too.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: mlt-work
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 1Gi
---
apiVersion: v1
kind: Pod
metadata:
  name: mlt-files
spec:
  containers:
    - name: files
      image: debian:bookworm-slim
      command: ["sleep", "infinity"]
      volumeMounts:
        - { name: work, mountPath: /work }
  volumes:
    - name: work
      persistentVolumeClaim: { claimName: mlt-work }
