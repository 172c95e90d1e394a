#include "ilot/planning/near.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace ilot::planning {
namespace {

bool FreeCell(const CSpaceGrid& grid, int64_t cell) {
  return cell >= 0 && grid.occupancy[static_cast<size_t>(cell)] == 0 &&
         grid.distance[static_cast<size_t>(cell)] > 0.0F;
}

/// b moved by whole periods on the grid's periodic axes to be nearest a (the short way round, as
/// the path is driven).
Eigen::VectorXd Unwrapped(const CSpaceGrid& grid, const Eigen::VectorXd& a, Eigen::VectorXd b) {
  for (int k = 0; k < grid.topology.Rank() && k < b.size(); ++k) {
    if (!grid.topology.Periodic(k)) continue;
    const double period =
        grid.topology.Dim(k) * (grid.resolution.empty() ? 1.0 : grid.resolution[k]);
    b[k] -= period * std::round((b[k] - a[k]) / period);
  }
  return b;
}

struct Connection {
  bool ok = false;
  int64_t cell = -1;
  NearSegment segment{};  ///< q -> the cell's centre (continuous joint values)
  int tried = 0;
  std::string detail{};
};

/// The nearest free cell around q whose straight segment from q is exact-clear (see near.h).
Connection Connect(const CSpaceGrid& grid, const ExactChecker& exact, const Eigen::VectorXd& q,
                   const NearOptions& o, const StopCondition& stop,
                   const std::vector<int64_t>& excluded) {
  Connection out;
  const GridTopology& t = grid.topology;
  const int rank = t.Rank();
  const CellPoint u = grid.CoordsOf(q);
  Coord c0{};
  for (int a = 0; a < rank; ++a) c0[a] = static_cast<int>(std::lround(u[a]));
  auto res = [&](int a) { return grid.resolution.empty() ? 1.0 : grid.resolution[a]; };
  double best_fail = 0.0;
  for (int r = 1; r <= o.max_radius_cells && out.tried < o.max_candidates; ++r) {
    struct Cand {
      double dist;
      int64_t cell;
      Eigen::VectorXd target;
    };
    std::vector<Cand> shell;
    // Every offset of the cube [-r, r]^rank on its surface (Chebyshev norm r).
    Coord off{};
    for (int a = 0; a < rank; ++a) off[a] = -r;
    while (true) {
      int cheb = 0;
      for (int a = 0; a < rank; ++a) cheb = std::max(cheb, std::abs(off[a]));
      if (cheb == r) {
        Coord c{};
        for (int a = 0; a < rank; ++a) c[a] = c0[a] + off[a];
        Coord n = c;
        if (t.Normalize(n)) {
          const int64_t cell = t.Index(n);
          if (FreeCell(grid, cell) &&
              std::find(excluded.begin(), excluded.end(), cell) == excluded.end()) {
            Eigen::VectorXd target = q;
            for (int a = 0; a < rank; ++a) target[a] = q[a] + (c[a] - u[a]) * res(a);
            shell.push_back({(target - q).norm(), cell, std::move(target)});
          }
        }
      }
      int a = 0;
      while (a < rank && ++off[a] > r) off[a++] = -r;
      if (a == rank) break;
    }
    std::sort(shell.begin(), shell.end(),
              [](const Cand& x, const Cand& y) { return x.dist < y.dist; });
    for (const Cand& cand : shell) {
      if (out.tried >= o.max_candidates || stop()) break;
      ++out.tried;
      const SegmentCheck s = exact.CheckJointSegment(q, cand.target, o.connect_margin_m);
      if (s.ok) {
        out.ok = true;
        out.cell = cand.cell;
        out.segment.joints = {q, cand.target};
        out.segment.min_clearance_m = s.min_clearance_m;
        out.segment.min_clearance_cells = grid.distance[static_cast<size_t>(cand.cell)];
        out.segment.speed_scale = o.connect_speed_scale;
        return out;
      }
      best_fail = std::max(best_fail, s.min_clearance_m);
    }
  }
  out.detail = absl::StrFormat(
      "no free C-cell within %d cells joins it by a segment clear by %.3f m (%d tried, best "
      "clearance %.4f m)",
      o.max_radius_cells, o.connect_margin_m, out.tried, best_fail);
  return out;
}

}  // namespace

std::string_view SegmentKindName(SegmentKind kind) {
  switch (kind) {
    case SegmentKind::kConnectStart:
      return "connect_start";
    case SegmentKind::kGrid:
      return "grid";
    case SegmentKind::kConnectGoal:
      return "connect_goal";
    case SegmentKind::kApproach:
      return "approach";
    case SegmentKind::kRetreat:
      return "retreat";
  }
  return "unknown";
}

std::vector<Eigen::VectorXd> NearPlan::Joints() const {
  std::vector<Eigen::VectorXd> out;
  for (const NearSegment& s : segments) {
    for (const Eigen::VectorXd& q : s.joints) {
      if (out.empty() || out.back().size() != q.size() || !out.back().isApprox(q, 1e-12))
        out.push_back(q);
    }
  }
  return out;
}

NearPlan PlanNear(Planner& planner, const CSpaceGrid& grid, const ExactChecker& exact,
                  const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                  const NearOptions& options, const StopCondition& stop, const util::Clock& clock) {
  const int64_t t0 = clock.MonotonicNs();
  NearPlan out;
  auto done = [&]() -> NearPlan& {
    out.plan_time_s = static_cast<double>(clock.MonotonicNs() - t0) * 1e-9;
    return out;
  };
  if (auto st = grid.Validate(); !st.ok()) {
    out.detail = std::string(st.message());
    return done();
  }
  const int rank = grid.topology.Rank();
  if (start.size() != rank || goal.size() != rank || !start.allFinite() || !goal.allFinite()) {
    out.detail = absl::StrCat("start / goal need ", rank, " finite joint values");
    return done();
  }
  const int64_t s_cell = grid.CellAtJoints(start), g_cell = grid.CellAtJoints(goal);
  if (s_cell < 0 || g_cell < 0) {
    out.detail = "start or goal outside the C-space grid";
    return done();
  }
  // One end: its cell, or an exact-checked connection to a free cell not in `excluded`.
  auto end = [&](const Eigen::VectorXd& q, int64_t cell, bool is_start,
                 const std::vector<int64_t>& excluded, Connection* c) {
    *c = Connection{};
    if (FreeCell(grid, cell)) {
      c->ok = true;
      c->cell = cell;
      return true;
    }
    const double clearance = exact.Clearance(q);
    (is_start ? out.start_clearance_m : out.goal_clearance_m) = clearance;
    const char* what = is_start ? "start" : "goal";
    if (clearance < options.margin_m) {
      out.status = is_start ? PlanStatus::kStartInCollision : PlanStatus::kGoalInCollision;
      out.detail = absl::StrFormat(
          "%s cell is a C-obstacle and the exact %s configuration is clear by %.4f m only "
          "(margin %.3f m)",
          what, what, clearance, options.margin_m);
      return false;
    }
    *c = Connect(grid, exact, q, options, stop, excluded);
    out.candidates_tried += c->tried;
    if (!c->ok) {
      out.status = stop()
                       ? PlanStatus::kStopped
                       : (is_start ? PlanStatus::kStartInCollision : PlanStatus::kGoalInCollision);
      out.detail =
          absl::StrFormat("%s cell is a C-obstacle, the exact %s is clear by %.4f m, but %s", what,
                          what, clearance, c->detail);
      return false;
    }
    return true;
  };
  Connection sc, gc;
  std::vector<int64_t> s_excluded, g_excluded;
  double grid_checked_m = std::numeric_limits<double>::infinity();
  for (int attempt = 0; attempt < std::max(1, options.max_plans); ++attempt) {
    if (!end(start, s_cell, true, s_excluded, &sc)) return done();
    if (!end(goal, g_cell, false, g_excluded, &gc)) return done();
    out.start_connected = !sc.segment.joints.empty();
    out.goal_connected = !gc.segment.joints.empty();
    out.grid =
        planner.Plan(grid, {.start = sc.cell, .goal = gc.cell, .stop = stop, .clock = &clock});
    out.status = out.grid.status;
    out.detail = out.grid.detail;
    grid_checked_m = std::numeric_limits<double>::infinity();
    if (out.status == PlanStatus::kSuccess && options.grid_check_below_cells > 0) {
      // Edges near obstacles: the C-space judged only their ends' cell centres.
      const auto& j = out.grid.joints;
      for (size_t i = 0; i + 1 < j.size(); ++i) {
        if (grid.DistanceAt(grid.CoordsOf(j[i])) >= options.grid_check_below_cells &&
            grid.DistanceAt(grid.CoordsOf(j[i + 1])) >= options.grid_check_below_cells)
          continue;
        const SegmentCheck e = exact.CheckJointSegment(j[i], Unwrapped(grid, j[i], j[i + 1]),
                                                       options.connect_margin_m);
        grid_checked_m = std::min(grid_checked_m, e.min_clearance_m);
        if (!e.ok) {
          out.status = PlanStatus::kGoalUnreachable;
          out.detail = absl::StrCat("grid path edge ", i,
                                    " near an obstacle fails the exact check: ", e.detail);
          break;
        }
      }
    }
    if (out.status != PlanStatus::kGoalUnreachable) break;
    if (!out.start_connected && !out.goal_connected) break;  // nothing else to try
    if (out.start_connected) s_excluded.push_back(sc.cell);
    if (out.goal_connected) g_excluded.push_back(gc.cell);
  }
  if (out.status != PlanStatus::kSuccess) return done();
  if (out.start_connected) {
    sc.segment.kind = SegmentKind::kConnectStart;
    out.segments.push_back(sc.segment);
  }
  NearSegment g;
  g.kind = SegmentKind::kGrid;
  g.joints = out.grid.joints;
  if (!out.start_connected) g.joints.insert(g.joints.begin(), start);
  if (!out.goal_connected) g.joints.push_back(goal);
  g.min_clearance_m = grid_checked_m;
  g.min_clearance_cells = out.grid.min_clearance;
  out.segments.push_back(std::move(g));
  if (out.goal_connected) {
    // The connection was checked goal -> cell; driven cell -> goal.
    NearSegment s = gc.segment;
    s.kind = SegmentKind::kConnectGoal;
    std::reverse(s.joints.begin(), s.joints.end());
    out.segments.push_back(std::move(s));
  }
  return done();
}

ApproachPlan PlanApproach(const ExactChecker& approach_exact, const ExactChecker& retreat_exact,
                          const Eigen::VectorXd& station, const Approach& approach,
                          const NearOptions& options) {
  ApproachPlan out;
  const double norm = approach.direction_0.norm();
  if (!approach.direction_0.allFinite() || !(norm > 1e-9)) {
    out.detail = "approach direction must be a finite non-zero vector";
    return out;
  }
  if (!std::isfinite(approach.distance_m) || !(approach.distance_m > 0.0)) {
    out.detail = "approach distance must be finite and > 0";
    return out;
  }
  const Eigen::Vector3d back = -approach.direction_0 / norm * approach.distance_m;
  // The line is solved from the station backwards (IK seeded at the station), so the station is
  // reached exactly; the approach drives it the other way.
  const SegmentCheck line =
      approach_exact.CheckCartesianSegment(station, back, options.approach_margin_m);
  if (!line.ok) {
    out.detail = absl::StrCat("approach: ", line.detail);
    return out;
  }
  out.pre_grasp = line.joints.back();
  out.approach.kind = SegmentKind::kApproach;
  out.approach.joints.assign(line.joints.rbegin(), line.joints.rend());
  out.approach.min_clearance_m = line.min_clearance_m;
  out.approach.speed_scale = options.approach_speed_scale;
  // The retreat follows the same joint waypoints back up, checked with what it carries.
  out.retreat.kind = SegmentKind::kRetreat;
  out.retreat.joints = line.joints;
  out.retreat.speed_scale = options.approach_speed_scale;
  out.retreat.min_clearance_m = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i + 1 < line.joints.size(); ++i) {
    const SegmentCheck piece = retreat_exact.CheckJointSegment(line.joints[i], line.joints[i + 1],
                                                               options.approach_margin_m);
    out.retreat.min_clearance_m = std::min(out.retreat.min_clearance_m, piece.min_clearance_m);
    if (!piece.ok) {
      out.detail = absl::StrCat("retreat: ", piece.detail);
      return out;
    }
  }
  out.ok = true;
  return out;
}

StationPlan PlanToStation(Planner& planner, const CSpaceGrid& grid, const ExactChecker& exact,
                          const ExactChecker& retreat_exact, const Eigen::VectorXd& start,
                          const Eigen::VectorXd& station, const std::optional<Approach>& approach,
                          const NearOptions& options, const StopCondition& stop,
                          const util::Clock& clock) {
  StationPlan out;
  if (!approach) {
    out.plan = PlanNear(planner, grid, exact, start, station, options, stop, clock);
    return out;
  }
  const int64_t t0 = clock.MonotonicNs();
  out.approach = PlanApproach(exact, retreat_exact, station, *approach, options);
  if (!out.approach.ok) {
    out.plan.status = PlanStatus::kGoalInCollision;
    out.plan.detail = out.approach.detail;
    out.plan.plan_time_s = static_cast<double>(clock.MonotonicNs() - t0) * 1e-9;
    return out;
  }
  out.plan = PlanNear(planner, grid, exact, start, out.approach.pre_grasp, options, stop, clock);
  if (out.plan.status == PlanStatus::kSuccess) out.plan.segments.push_back(out.approach.approach);
  out.plan.plan_time_s = static_cast<double>(clock.MonotonicNs() - t0) * 1e-9;
  return out;
}

}  // namespace ilot::planning
