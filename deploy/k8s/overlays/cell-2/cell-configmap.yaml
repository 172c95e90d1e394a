# The settings of cell-2, as environment variables of every ilot container (envFrom): the planning
# robot (a file of ConfigMap ilot-robots), perception's and the safety monitor's grid
# (ox,oy,oz,cell,nx,ny,nz), the LUT's file name on the shared volume and its shard count
# (= the Indexed Job's completions, lut-build-shards.yaml).
apiVersion: v1
kind: ConfigMap
metadata:
  name: ilot-cell
data:
  ILOT_CELL: cell-2
  ILOT_PLANNING_ROBOT: baxter-right.yaml
  ILOT_GRID: "-1.0125,-1.0125,-0.6625,0.025,81,81,61"   # the robot's reference_grid
  ILOT_LUT: baxter-table.lut
  ILOT_LUT_SHARDS: "8"
