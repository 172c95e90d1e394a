apiVersion: v1
kind: Namespace
metadata:
  name: ilot-cell-1
