# The LUT build's shard count of cell-2 (= ILOT_LUT_SHARDS of cell-configmap.yaml).
apiVersion: batch/v1
kind: Job
metadata:
  name: ilot-lut-shards
spec:
  completions: 8
  parallelism: 8
