# The cell's control loop (ilot-sim, perception, cspace, planning, safety-monitor: one replica
# each) must not be evicted by a voluntary disruption (node drain, cluster upgrade) while the cell
# runs: losing any of them holds the robot in a protective stop. Drain a cell's node after
# stopping the cell (scale its Deployments to 0), not under it.
# The mission service (a StatefulSet with its database on a volume) may move.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: ilot-control-loop
spec:
  maxUnavailable: 0
  selector:
    matchLabels: {ilot.io/control-loop: "true"}
