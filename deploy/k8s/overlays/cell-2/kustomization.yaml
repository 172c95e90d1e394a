# Cell cell-2: baxter-table (scenarios/baxter-table.yaml): Baxter's right arm.
#   kubectl apply -k deploy/k8s/overlays/cell-2     (after creating Secret ilot-tls in ilot-cell-2)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: ilot-cell-2
labels:
  - pairs:
      ilot.io/cell: cell-2
    includeSelectors: false
    includeTemplates: true
resources:
  - namespace.yaml
  - ../../base
  - cell-configmap.yaml
  - scenario-configmap.yaml
patches:
  - path: lut-build-shards.yaml
  - path: resources.yaml
images:
  - name: ilot
    newName: localhost/ilot
    newTag: latest
