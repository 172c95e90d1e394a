# planning: replans on every C-space update from cspace.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: planning
  labels: {app.kubernetes.io/name: planning, app.kubernetes.io/component: planning, ilot.io/control-loop: "true"}
spec:
  replicas: 1
  strategy: {type: Recreate}
  selector:
    matchLabels: {app.kubernetes.io/name: planning}
  template:
    metadata:
      labels: {app.kubernetes.io/name: planning, app.kubernetes.io/component: planning, ilot.io/control-loop: "true"}
      annotations: {prometheus.io/scrape: "true", prometheus.io/port: "9463"}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      terminationGracePeriodSeconds: 15
      containers:
        - name: planning
          image: ilot
          command: [/usr/local/bin/planning]
          args:
            - --robot
            - "/etc/ilot/robots/$(ILOT_PLANNING_ROBOT)"
            - --cspace
            - "cspace:50062"
            - --perception
            - "perception:50065"
            - --listen
            - "0.0.0.0:50063"
            - --metrics-listen
            - "0.0.0.0:9463"
          envFrom:
            - configMapRef: {name: ilot-cell}
          env:
            - {name: ILOT_SERVICE, value: planning}
            - {name: ILOT_HEALTH_ADDR, value: "127.0.0.1:50063"}
          ports:
            - {name: grpc, containerPort: 50063}
            - {name: metrics, containerPort: 9463}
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
          # Measured on cell-1 (tests/deploy/observability_test.py): peak RSS 24 MiB, 0.02 cores.
          resources:
            requests: {cpu: 250m, memory: 64Mi}
            limits: {memory: 256Mi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: robots, mountPath: /etc/ilot/robots, readOnly: true}
            - {name: tls, mountPath: /etc/ilot/tls, readOnly: true}
            - {name: tmp, mountPath: /tmp}
      volumes:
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
  name: planning
  labels: {app.kubernetes.io/name: planning}
spec:
  selector: {app.kubernetes.io/name: planning}
  ports:
    - {name: grpc, port: 50063, targetPort: grpc, appProtocol: grpc}
    - {name: metrics, port: 9463, targetPort: metrics}
