# ilot-plc-gateway (clients/plc_gateway): Modbus TCP for the cell's PLC in front of the mission
# service, whose NetworkPolicy (network-policy.yaml) lets pods named ilot-plc-gateway in. Not a
# gRPC server: no /metrics (the mission service counts its calls), and its probes read its Modbus
# heartbeat (ilot-healthcheck with ILOT_SERVICE=plc-gateway: mbpoll, input register 0 moving).
# It listens on 1502 (a non-root process cannot bind 502); the Service answers the PLC on 502.
# A PLC outside the cluster reaches it through a LoadBalancer or NodePort an overlay adds.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ilot-plc-gateway
  labels: {app.kubernetes.io/name: ilot-plc-gateway, app.kubernetes.io/component: plc-gateway}
spec:
  replicas: 1     # one gateway per PLC: its request counter and idempotency keys are its own
  strategy: {type: Recreate}
  selector:
    matchLabels: {app.kubernetes.io/name: ilot-plc-gateway}
  template:
    metadata:
      labels: {app.kubernetes.io/name: ilot-plc-gateway, app.kubernetes.io/component: plc-gateway}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      terminationGracePeriodSeconds: 10
      containers:
        - name: ilot-plc-gateway
          image: ilot
          command: [/usr/local/bin/ilot-plc-gateway]
          args:
            - --scenario
            - /etc/ilot/cell/scenario.yaml
            - --mission
            - "mission:50067"
            - --listen-modbus
            - "0.0.0.0:1502"
            - --gateway-id
            - "$(ILOT_CELL)-plc"
          envFrom:
            - configMapRef: {name: ilot-cell}
          env:
            - {name: ILOT_SERVICE, value: plc-gateway}
            - {name: ILOT_HEALTH_ADDR, value: "127.0.0.1:1502"}
          ports:
            - {name: modbus, containerPort: 1502}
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
          # Measured in the container test (tests/deploy/container_test.py prints it): peak RSS
          # 25 MiB, 0.25 s CPU in its first minute (heartbeat 10 Hz, Watch + Telemetry followers).
          resources:
            requests: {cpu: 50m, memory: 32Mi}
            limits: {memory: 128Mi}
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
  name: ilot-plc-gateway
  labels: {app.kubernetes.io/name: ilot-plc-gateway}
spec:
  selector: {app.kubernetes.io/name: ilot-plc-gateway}
  ports:
    - {name: modbus, port: 502, targetPort: modbus, protocol: TCP}
