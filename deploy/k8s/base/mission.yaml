# mission: the MES-facing API (services/mission, planned: it lands with its own issue). Its
# SQLite database is on a volume of its own (volumeClaimTemplates), so a restarted or rescheduled
# pod finds every mission again; one replica (SQLite has one writer).
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: mission
  labels: {app.kubernetes.io/name: mission, app.kubernetes.io/component: mission}
spec:
  serviceName: mission
  replicas: 1
  podManagementPolicy: OrderedReady
  selector:
    matchLabels: {app.kubernetes.io/name: mission}
  template:
    metadata:
      labels: {app.kubernetes.io/name: mission, app.kubernetes.io/component: mission}
      annotations: {prometheus.io/scrape: "true", prometheus.io/port: "9467"}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      terminationGracePeriodSeconds: 30
      containers:
        - name: mission
          image: ilot
          command: [/usr/local/bin/mission]
          args:
            - --db
            - /var/lib/ilot/mission/missions.db
            - --scenario
            - /etc/ilot/cell/scenario.yaml
            - --robot
            - "/etc/ilot/robots/$(ILOT_PLANNING_ROBOT)"
            - --planning
            - "planning:50063"
            - --controller
            - "ilot-sim:50064"
            - --cspace
            - "cspace:50062"
            - --safety
            - "safety-monitor:50066"
            - --perception
            - "perception:50065"
            - --listen
            - "0.0.0.0:50067"
            - --metrics-listen
            - "0.0.0.0:9467"
          envFrom:
            - configMapRef: {name: ilot-cell}
          env:
            - {name: ILOT_SERVICE, value: mission}
            - {name: ILOT_HEALTH_ADDR, value: "127.0.0.1:50067"}
          ports:
            - {name: grpc, containerPort: 50067}
            - {name: metrics, containerPort: 9467}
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
          resources:
            requests: {cpu: 100m, memory: 64Mi}
            limits: {memory: 256Mi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: mission-db, mountPath: /var/lib/ilot/mission}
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
  volumeClaimTemplates:
    - metadata:
        name: mission-db
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests:
            storage: 5Gi
---
apiVersion: v1
kind: Service
metadata:
  name: mission
  labels: {app.kubernetes.io/name: mission}
spec:
  selector: {app.kubernetes.io/name: mission}
  ports:
    - {name: grpc, port: 50067, targetPort: grpc, appProtocol: grpc}
    - {name: metrics, port: 9467, targetPort: metrics}
