# safety-monitor: the only commander of the robot controller (here ilot-sim).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: safety-monitor
  labels: {app.kubernetes.io/name: safety-monitor, app.kubernetes.io/component: safety, ilot.io/control-loop: "true"}
spec:
  replicas: 1
  strategy: {type: Recreate}
  selector:
    matchLabels: {app.kubernetes.io/name: safety-monitor}
  template:
    metadata:
      labels: {app.kubernetes.io/name: safety-monitor, app.kubernetes.io/component: safety, ilot.io/control-loop: "true"}
      annotations: {prometheus.io/scrape: "true", prometheus.io/port: "9466"}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      terminationGracePeriodSeconds: 15
      containers:
        - name: safety-monitor
          image: ilot
          command: [/usr/local/bin/safety-monitor]
          args:
            - --scenario
            - /etc/ilot/cell/scenario.yaml
            - --robot
            - "/etc/ilot/robots/$(ILOT_PLANNING_ROBOT)"
            - --grid
            - "$(ILOT_GRID)"
            - --perception
            - "perception:50065"
            - --cspace
            - "cspace:50062"
            - --planning
            - "planning:50063"
            - --controller
            - "ilot-sim:50064"
            - --listen
            - "0.0.0.0:50066"
            - --metrics-listen
            - "0.0.0.0:9466"
          envFrom:
            - configMapRef: {name: ilot-cell}
          env:
            - {name: ILOT_SERVICE, value: safety-monitor}
            - {name: ILOT_HEALTH_ADDR, value: "127.0.0.1:50066"}
          ports:
            - {name: grpc, containerPort: 50066}
            - {name: metrics, containerPort: 9466}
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
          # Measured on cell-1 (tests/deploy/observability_test.py): peak RSS 28 MiB, 0.09 cores.
          resources:
            requests: {cpu: 250m, memory: 64Mi}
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
  name: safety-monitor
  labels: {app.kubernetes.io/name: safety-monitor}
spec:
  selector: {app.kubernetes.io/name: safety-monitor}
  ports:
    - {name: grpc, port: 50066, targetPort: grpc, appProtocol: grpc}
    - {name: metrics, port: 9466, targetPort: metrics}
