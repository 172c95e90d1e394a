# cell-2's grid (81 x 81 x 61 cells) is 29 times cell-1's and its LUT the full Baxter reference:
# more memory for perception (the grid), cspace (the memory-mapped LUT counts against the limit
# once paged in) and planning (4-D distance maps). NOT measured (cell-1's figures scaled):
# measure with tests/deploy/observability_test.py on this cell's settings before production.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: perception
spec:
  template:
    spec:
      containers:
        - name: perception
          resources:
            requests: {cpu: "1", memory: 256Mi}
            limits: {memory: 1Gi}
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: cspace
spec:
  template:
    spec:
      containers:
        - name: cspace
          resources:
            requests: {cpu: 500m, memory: 512Mi}
            limits: {memory: 2Gi}
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: planning
spec:
  template:
    spec:
      containers:
        - name: planning
          resources:
            requests: {cpu: "1", memory: 256Mi}
            limits: {memory: 1Gi}
