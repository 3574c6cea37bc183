# The shared volume every part writes to and the merge reads: ReadWriteMany
# (NFS, CephFS, a cloud file store). Set storageClassName to one of yours.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: caustica-data
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 10Gi
