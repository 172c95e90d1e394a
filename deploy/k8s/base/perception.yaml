# perception: the semantic grid, fed by ilot-sim's sensor streams (--sim).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: perception
  labels: {app.kubernetes.io/name: perception, app.kubernetes.io/component: perception, ilot.io/control-loop: "true"}
spec:
  replicas: 1
  strategy: {type: Recreate}
  selector:
    matchLabels: {app.kubernetes.io/name: perception}
  template:
    metadata:
      labels: {app.kubernetes.io/name: perception, app.kubernetes.io/component: perception, ilot.io/control-loop: "true"}
      annotations: {prometheus.io/scrape: "true", prometheus.io/port: "9465"}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      terminationGracePeriodSeconds: 15
      containers:
        - name: perception
          image: ilot
          command: [/usr/local/bin/perception]
          args:
            - --scenario
            - /etc/ilot/cell/scenario.yaml
            - --grid
            - "$(ILOT_GRID)"
            - --sim
            - "ilot-sim:50064"
            - --listen
            - "0.0.0.0:50065"
            - --metrics-listen
            - "0.0.0.0:9465"
          envFrom:
            - configMapRef: {name: ilot-cell}
          env:
            - {name: ILOT_SERVICE, value: perception}
            - {name: ILOT_HEALTH_ADDR, value: "127.0.0.1:50065"}
          ports:
            - {name: grpc, containerPort: 50065}
            - {name: metrics, containerPort: 9465}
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
          # Measured on cell-1 (tests/deploy/observability_test.py): peak RSS 55 MiB, 0.13 cores.
          resources:
            requests: {cpu: 250m, memory: 96Mi}
            limits: {memory: 384Mi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: scenario, mountPath: /etc/ilot/cell, readOnly: true}
            - {name: robots, mountPath: /etc/ilot/robots, readOnly: true}
            - {name: tls, mountPath: /etc/ilot/tls, readOnly: true}
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: scenario
          configMap: {name: ilot-scenario}
        - name: robots
          configMap: {name: ilot-robots}
        - name: tls
          secret: {secretName: ilot-tls, defaultMode: 288}   # 0440: group-readable (fsGroup)
        - name: tmp
          emptyDir: {}
---
apiVersion: v1
kind: Service
metadata:
  name: perception
  labels: {app.kubernetes.io/name: perception}
spec:
  selector: {app.kubernetes.io/name: perception}
  ports:
    - {name: grpc, port: 50065, targetPort: grpc, appProtocol: grpc}
    - {name: metrics, port: 9465, targetPort: metrics}
