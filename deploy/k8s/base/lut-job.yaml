# lut-job: builds and caches LUTs on request (ilotctl lut build --server lut-job:50061), its
# cache on the shared LUT volume; its shard workers are processes in its own pod. The cell's own
# LUT is built by the Indexed Job of lut-build-job.yaml, with the same worker command.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lut-job
  labels: {app.kubernetes.io/name: lut-job, app.kubernetes.io/component: lut}
spec:
  replicas: 1
  strategy: {type: Recreate}
  selector:
    matchLabels: {app.kubernetes.io/name: lut-job}
  template:
    metadata:
      labels: {app.kubernetes.io/name: lut-job, app.kubernetes.io/component: lut}
      annotations: {prometheus.io/scrape: "true", prometheus.io/port: "9461"}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      containers:
        - name: lut-job
          image: ilot
          command: [/usr/local/bin/lut-job]
          args: [--cache, /var/lib/ilot/luts, --listen, "0.0.0.0:50061", --metrics-listen, "0.0.0.0:9461"]
          env:
            - {name: ILOT_SERVICE, value: lut-job}
            - {name: ILOT_HEALTH_ADDR, value: "127.0.0.1:50061"}
          ports:
            - {name: grpc, containerPort: 50061}
            - {name: metrics, containerPort: 9461}
          livenessProbe:
            exec: {command: [/usr/local/bin/ilot-healthcheck]}
            initialDelaySeconds: 5
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          readinessProbe:
            exec: {command: [/usr/local/bin/ilot-healthcheck]}
            periodSeconds: 5
            timeoutSeconds: 5
          # Idle: peak RSS 22 MiB (cell-1); a build runs its shard workers in this pod's limit.
          resources:
            requests: {cpu: 100m, memory: 64Mi}
            limits: {memory: 2Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: luts, mountPath: /var/lib/ilot/luts}
            - {name: tls, mountPath: /etc/ilot/tls, readOnly: true}
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: luts
          persistentVolumeClaim: {claimName: ilot-luts}
        - name: tls
          secret: {secretName: ilot-tls, defaultMode: 288}   # 0440: group-readable (fsGroup)
        - name: tmp
          emptyDir: {}
---
apiVersion: v1
kind: Service
metadata:
  name: lut-job
  labels: {app.kubernetes.io/name: lut-job}
spec:
  selector: {app.kubernetes.io/name: lut-job}
  ports:
    - {name: grpc, port: 50061, targetPort: grpc, appProtocol: grpc}
    - {name: metrics, port: 9461, targetPort: metrics}
