# ilot for one cell, the parts every cell shares. A cell is an overlay (../overlays/<cell>): its
# namespace, its scenario (ConfigMap ilot-scenario), its settings (ConfigMap ilot-cell: planning
# robot, grid, LUT) and the LUT build's shard count.
#   kubectl apply -k deploy/k8s/overlays/cell-1
# Validated offline by tests/deploy/k8s_test.py (every object against the Kubernetes API models).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/part-of: ilot
    includeSelectors: false
    includeTemplates: true
resources:
  - storage.yaml
  - robots-configmap.yaml
  - lut-job.yaml
  - lut-build-job.yaml
  - ilot-sim.yaml
  - perception.yaml
  - cspace.yaml
  - planning.yaml
  - safety-monitor.yaml
  - mission.yaml
  - plc-gateway.yaml
  - network-policy.yaml
  - pod-disruption-budget.yaml
images:
  - name: ilot
    newName: localhost/ilot
    newTag: latest
