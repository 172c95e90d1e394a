# Only the MES client and the PLC gateway (pods labelled app.kubernetes.io/name ilot-mes-client
# or ilot-plc-gateway, in any namespace) reach the mission API; Prometheus (pods named
# prometheus, any namespace) scrapes its metrics port. Everything else is refused.
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: mission-api
spec:
  podSelector:
    matchLabels: {app.kubernetes.io/name: mission}
  policyTypes: [Ingress]
  ingress:
    - from:
        - namespaceSelector: {}
          podSelector:
            matchExpressions:
              - {key: app.kubernetes.io/name, operator: In, values: [ilot-mes-client, ilot-plc-gateway]}
      ports:
        - {protocol: TCP, port: 50067}
    - from:
        - namespaceSelector: {}
          podSelector:
            matchLabels: {app.kubernetes.io/name: prometheus}
      ports:
        - {protocol: TCP, port: 9467}
