#include "ilot/planning/planner.h"

#include "absl/strings/str_cat.h"

namespace ilot::planning {

std::string_view PlanStatusName(PlanStatus status) {
  switch (status) {
    case PlanStatus::kSuccess:
      return "SUCCESS";
    case PlanStatus::kInvalidInput:
      return "INVALID_INPUT";
    case PlanStatus::kStartInCollision:
      return "START_IN_COLLISION";
    case PlanStatus::kGoalInCollision:
      return "GOAL_IN_COLLISION";
    case PlanStatus::kGoalUnreachable:
      return "GOAL_UNREACHABLE";
    case PlanStatus::kTimeout:
      return "TIMEOUT";
  }
  return "UNKNOWN";
}

PlanStatus CheckRequest(const CSpaceGrid& grid, const PlanRequest& request, std::string* detail) {
  if (auto st = grid.Validate(); !st.ok()) {
    *detail = std::string(st.message());
    return PlanStatus::kInvalidInput;
  }
  const int64_t n = grid.topology.Cells();
  if (request.start < 0 || request.start >= n || request.goal < 0 || request.goal >= n) {
    *detail = absl::StrCat("start ", request.start, " / goal ", request.goal, " outside [0, ", n,
                           ")");
    return PlanStatus::kInvalidInput;
  }
  if (grid.occupancy[request.start] != 0 || !(grid.distance[request.start] > 0.0F)) {
    *detail = "start cell is a C-obstacle";
    return PlanStatus::kStartInCollision;
  }
  if (grid.occupancy[request.goal] != 0 || !(grid.distance[request.goal] > 0.0F)) {
    *detail = "goal cell is a C-obstacle";
    return PlanStatus::kGoalInCollision;
  }
  return PlanStatus::kSuccess;
}

void FinishGridPath(const CSpaceGrid& grid, PlanResult& result) {
  std::vector<CellPoint> pts;
  pts.reserve(result.cells.size());
  result.joints.clear();
  result.joints.reserve(result.cells.size());
  for (const int64_t c : result.cells) {
    const Coord cc = grid.topology.Coords(c);
    CellPoint u{};
    for (int a = 0; a < grid.topology.Rank(); ++a) u[a] = cc[a];
    pts.push_back(u);
    result.joints.push_back(grid.JointsOf(u));
  }
  const PathMetrics m = EvaluatePath(grid, pts);
  result.length = m.length;
  result.min_clearance = m.min_clearance;
  result.cumulative_clearance = m.cumulative_clearance;
}

}  // namespace ilot::planning
