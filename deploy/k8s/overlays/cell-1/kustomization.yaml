# Cell cell-1: scara-table (scenarios/scara-table.yaml): the ABB IRB 910SC on a table, planar planning, 5 cm grid.
#   kubectl apply -k deploy/k8s/overlays/cell-1     (after creating Secret ilot-tls in ilot-cell-1)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: ilot-cell-1
labels:
  - pairs:
      ilot.io/cell: cell-1
    includeSelectors: false
    includeTemplates: true
resources:
  - namespace.yaml
  - ../../base
  - cell-configmap.yaml
  - scenario-configmap.yaml
patches:
  - path: lut-build-shards.yaml
images:
  - name: ilot
    newName: localhost/ilot
    newTag: latest
