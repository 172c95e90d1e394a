# The settings of cell-1, as environment variables of every ilot container (envFrom): the planning
# robot (a file of ConfigMap ilot-robots), perception's and the safety monitor's grid
# (ox,oy,oz,cell,nx,ny,nz), the LUT's file name on the shared volume and its shard count
# (= the Indexed Job's completions, lut-build-shards.yaml).
apiVersion: v1
kind: ConfigMap
metadata:
  name: ilot-cell
data:
  ILOT_CELL: cell-1
  ILOT_PLANNING_ROBOT: abb-irb910sc-2d.yaml
  ILOT_GRID: "-0.6,-0.7,-0.25,0.05,32,32,18"
  ILOT_LUT: scara-table-2d-5cm.lut
  ILOT_LUT_SHARDS: "2"
