# cspace: memory-maps the cell's LUT from the shared volume (built by lut-build-job.yaml; the
# init container waits for it) and projects perception's grid deltas.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: cspace
  labels: {app.kubernetes.io/name: cspace, app.kubernetes.io/component: cspace, ilot.io/control-loop: "true"}
spec:
  replicas: 1
  strategy: {type: Recreate}
  selector:
    matchLabels: {app.kubernetes.io/name: cspace}
  template:
    metadata:
      labels: {app.kubernetes.io/name: cspace, app.kubernetes.io/component: cspace, ilot.io/control-loop: "true"}
      annotations: {prometheus.io/scrape: "true", prometheus.io/port: "9462"}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      terminationGracePeriodSeconds: 15
      initContainers:
        - name: wait-for-lut
          image: ilot
          command: [/bin/sh, -c]
          args: ["until [ -s /var/lib/ilot/luts/$(ILOT_LUT) ]; do echo waiting for $(ILOT_LUT); sleep 5; done"]
          envFrom:
            - configMapRef: {name: ilot-cell}
          resources:
            requests: {cpu: 10m, memory: 16Mi}
            limits: {memory: 32Mi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: luts, mountPath: /var/lib/ilot/luts, readOnly: true}
      containers:
        - name: cspace
          image: ilot
          command: [/usr/local/bin/cspace]
          args:
            - --lut
            - "/var/lib/ilot/luts/$(ILOT_LUT)"
            - --scenario
            - /etc/ilot/cell/scenario.yaml
            - --perception
            - "perception:50065"
            - --listen
            - "0.0.0.0:50062"
            - --metrics-listen
            - "0.0.0.0:9462"
          envFrom:
            - configMapRef: {name: ilot-cell}
          env:
            - {name: ILOT_SERVICE, value: cspace}
            - {name: ILOT_HEALTH_ADDR, value: "127.0.0.1:50062"}
          ports:
            - {name: grpc, containerPort: 50062}
            - {name: metrics, containerPort: 9462}
          livenessProbe:
            exec: {command: [/usr/local/bin/ilot-healthcheck]}
            initialDelaySeconds: 10
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          readinessProbe:
            exec: {command: [/usr/local/bin/ilot-healthcheck]}
            periodSeconds: 5
            timeoutSeconds: 5
          startupProbe:
            exec: {command: [/usr/local/bin/ilot-healthcheck]}
            periodSeconds: 5
            timeoutSeconds: 5
            failureThreshold: 60
          # Measured on cell-1 (tests/deploy/observability_test.py): peak RSS 28 MiB, 0.01 cores.
          resources:
            requests: {cpu: 100m, memory: 64Mi}
            limits: {memory: 256Mi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: scenario, mountPath: /etc/ilot/cell, readOnly: true}
            - {name: robots, mountPath: /etc/ilot/robots, readOnly: true}
            - {name: luts, mountPath: /var/lib/ilot/luts, readOnly: true}
            - {name: tls, mountPath: /etc/ilot/tls, readOnly: true}
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: scenario
          configMap: {name: ilot-scenario}
        - name: robots
          configMap: {name: ilot-robots}
        - name: luts
          persistentVolumeClaim: {claimName: ilot-luts, readOnly: true}
        - name: tls
          secret: {secretName: ilot-tls, defaultMode: 288}   # 0440: group-readable (fsGroup)
        - name: tmp
          emptyDir: {}
---
apiVersion: v1
kind: Service
metadata:
  name: cspace
  labels: {app.kubernetes.io/name: cspace}
spec:
  selector: {app.kubernetes.io/name: cspace}
  ports:
    - {name: grpc, port: 50062, targetPort: grpc, appProtocol: grpc}
    - {name: metrics, port: 9462, targetPort: metrics}
