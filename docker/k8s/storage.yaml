# Shared volumes for datasets and training runs (ReadWriteMany: every Ray pod mounts them).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: rex-data
  labels: {app.kubernetes.io/name: rex}
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 200Gi
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: rex-runs
  labels: {app.kubernetes.io/name: rex}
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 50Gi
