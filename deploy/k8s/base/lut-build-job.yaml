# The cell's LUT, built as a Kubernetes Indexed Job on the shared LUT volume: one pod per shard,
# each running the worker command lut-job runs locally (`ilotctl lut build --shard i/N`, i from
# JOB_COMPLETION_INDEX), then a merge Job joins the shards into the same bytes as a single build
# (checked by lut_test and lut_job_itest). The robot, grid, file name and shard count come from
# the cell's ConfigMap ilot-cell; `completions` must equal ILOT_LUT_SHARDS (the overlay sets both,
# tests/deploy/k8s_test.py checks it). cspace's init container waits for the merged file.
# A LUT already on the volume is kept (its content hash names the robot, grid and builder).
apiVersion: batch/v1
kind: Job
metadata:
  name: ilot-lut-shards
  labels: {app.kubernetes.io/name: ilot-lut-build, app.kubernetes.io/component: lut}
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 4
  ttlSecondsAfterFinished: 86400
  template:
    metadata:
      labels: {app.kubernetes.io/name: ilot-lut-build, app.kubernetes.io/component: lut}
    spec:
      restartPolicy: OnFailure
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      containers:
        - name: shard
          image: ilot
          command: [/bin/sh, -c]
          args:
            - >-
              if [ -s /luts/$(ILOT_LUT) ]; then echo "/luts/$(ILOT_LUT) exists"; exit 0; fi;
              mkdir -p /luts/shards &&
              exec /usr/local/bin/ilotctl lut build --robot /etc/ilot/robots/$(ILOT_PLANNING_ROBOT)
              --grid=$(ILOT_GRID) --shard env/$(ILOT_LUT_SHARDS) --threads 1 --progress-lines
              --out /luts/shards/$(ILOT_LUT).shard-${JOB_COMPLETION_INDEX}.lut
          envFrom:
            - configMapRef: {name: ilot-cell}
          resources:
            requests: {cpu: "1", memory: 512Mi}
            limits: {memory: 2Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: luts, mountPath: /luts}
            - {name: robots, mountPath: /etc/ilot/robots, readOnly: true}
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: luts
          persistentVolumeClaim: {claimName: ilot-luts}
        - name: robots
          configMap: {name: ilot-robots}
        - name: tmp
          emptyDir: {}
---
apiVersion: batch/v1
kind: Job
metadata:
  name: ilot-lut-merge
  labels: {app.kubernetes.io/name: ilot-lut-build, app.kubernetes.io/component: lut}
spec:
  backoffLimit: 2
  ttlSecondsAfterFinished: 86400
  template:
    metadata:
      labels: {app.kubernetes.io/name: ilot-lut-build, app.kubernetes.io/component: lut}
    spec:
      restartPolicy: OnFailure
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      containers:
        - name: merge
          image: ilot
          command: [/bin/sh, -c]
          # Waits for every shard (each appears only once complete: writes are atomic; the glob
          # leaves out the builder's side files, <shard>.lut.json). Kubernetes
          # expands $(ILOT_*) from the ConfigMap; the shell's own $(...) is left alone (no such variable).
          args:
            - >-
              lut=$(ILOT_LUT); shards=$(ILOT_LUT_SHARDS);
              if [ -s "/luts/$lut" ]; then echo "/luts/$lut exists"; exit 0; fi;
              until [ "$(ls /luts/shards/$lut.shard-*.lut 2>/dev/null | wc -l)" -eq "$shards" ]; do sleep 5; done &&
              /usr/local/bin/ilotctl lut merge --out "/luts/$lut" /luts/shards/$lut.shard-*.lut &&
              /usr/local/bin/ilotctl lut info "/luts/$lut" &&
              rm -f /luts/shards/$lut.shard-*.lut /luts/shards/$lut.shard-*.lut.json
          envFrom:
            - configMapRef: {name: ilot-cell}
          resources:
            requests: {cpu: "1", memory: 512Mi}
            limits: {memory: 2Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: luts, mountPath: /luts}
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: luts
          persistentVolumeClaim: {claimName: ilot-luts}
        - name: tmp
          emptyDir: {}
