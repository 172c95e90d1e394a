# Builds the Baxter reference LUT as a Kubernetes Indexed Job: one pod per shard, each running the
# same worker command lut-job runs locally (`ilotctl lut build --shard i/N`, with i taken from
# JOB_COMPLETION_INDEX), then a merge Job joins the shards into the same bytes as a single build.
# The image is the ilot runtime image (deploy/ Containerfile, next issue); /luts is a shared volume.
apiVersion: batch/v1
kind: Job
metadata:
  name: ilot-lut-baxter-shards
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 4
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: shard
          image: ilot:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              mkdir -p /luts/shards &&
              ilotctl lut build --robot /opt/ilot/robots/baxter-right.yaml
              --shard env/4 --threads 1 --progress-lines
              --out /luts/shards/baxter-right.shard-${JOB_COMPLETION_INDEX}.lut
          resources:
            requests: {cpu: "1", memory: "512Mi"}
            limits: {memory: "2Gi"}
          volumeMounts: [{name: luts, mountPath: /luts}]
      volumes:
        - name: luts
          persistentVolumeClaim: {claimName: ilot-luts}
---
apiVersion: batch/v1
kind: Job
metadata:
  name: ilot-lut-baxter-merge
spec:
  backoffLimit: 2
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: merge
          image: ilot:latest
          command: ["/bin/sh", "-c"]
          # Waits for the four shards (each appears only once complete: writes are atomic).
          args:
            - >-
              until [ "$(ls /luts/shards/baxter-right.shard-*.lut 2>/dev/null | wc -l)" -eq 4 ]; do sleep 5; done &&
              ilotctl lut merge --out /luts/baxter-right.lut /luts/shards/baxter-right.shard-*.lut &&
              ilotctl lut info /luts/baxter-right.lut
          volumeMounts: [{name: luts, mountPath: /luts}]
      volumes:
        - name: luts
          persistentVolumeClaim: {claimName: ilot-luts}
