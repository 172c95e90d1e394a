# The LUT cache, shared by lut-job (its cache), the LUT build Jobs (they write it) and cspace
# (it memory-maps the cell's LUT): ReadWriteMany. The mission database has its own volume
# (mission.yaml, volumeClaimTemplates).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: ilot-luts
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 20Gi
