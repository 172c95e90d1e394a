# The LUT build's shard count of cell-1 (= ILOT_LUT_SHARDS of cell-configmap.yaml).
apiVersion: batch/v1
kind: Job
metadata:
  name: ilot-lut-shards
spec:
  completions: 2
  parallelism: 2
