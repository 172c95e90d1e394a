# ilot-sim: the simulated cell (sensors + the robot controller the safety monitor commands).
# A cell with real hardware replaces it with its sensor drivers and the PLC gateway.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ilot-sim
  labels: {app.kubernetes.io/name: ilot-sim, app.kubernetes.io/component: simulator, ilot.io/control-loop: "true"}
spec:
  replicas: 1
  strategy: {type: Recreate}
  selector:
    matchLabels: {app.kubernetes.io/name: ilot-sim}
  template:
    metadata:
      labels: {app.kubernetes.io/name: ilot-sim, app.kubernetes.io/component: simulator, ilot.io/control-loop: "true"}
      annotations: {prometheus.io/scrape: "true", prometheus.io/port: "9464"}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      terminationGracePeriodSeconds: 15
      containers:
        - name: ilot-sim
          image: ilot
          command: [/usr/local/bin/ilot-sim]
          args:
            - --scenario
            - /etc/ilot/cell/scenario.yaml
            - --listen
            - "0.0.0.0:50064"
            - --metrics-listen
            - "0.0.0.0:9464"
          envFrom:
            - configMapRef: {name: ilot-cell}
          env:
            - {name: ILOT_SERVICE, value: ilot-sim}
            - {name: ILOT_HEALTH_ADDR, value: "127.0.0.1:50064"}
          ports:
            - {name: grpc, containerPort: 50064}
            - {name: metrics, containerPort: 9464}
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
          # Measured on cell-1 (tests/deploy/observability_test.py): peak RSS 39 MiB, 0.34 cores.
          resources:
            requests: {cpu: 500m, memory: 64Mi}
            limits: {memory: 256Mi}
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
  name: ilot-sim
  labels: {app.kubernetes.io/name: ilot-sim}
spec:
  selector: {app.kubernetes.io/name: ilot-sim}
  ports:
    - {name: grpc, port: 50064, targetPort: grpc, appProtocol: grpc}
    - {name: metrics, port: 9464, targetPort: metrics}
