// The one interface of every ilot C-space planner (skeleton A*, inflated-obstacle A*, OMPL
// RRTConnect and PRM baselines) and its common result. Expected outcomes are values
// (PlanStatus, OMPL style); nothing throws.
//
//   SkeletonAStar dut({.skeleton = {.delta = 2.0}});
//   PlanResult r = dut.Plan(grid, {.start = s, .goal = g});
//   if (r.status == PlanStatus::kSuccess) Follow(r.joints);
//
// Stopping: PlanRequest::stop (as OMPL's PlannerTerminationCondition) is polled in the search
// loops; once it is true, Plan() returns kStopped promptly (a newer C-space update, a deadline).
//
// Threading: a Planner keeps workspaces (and, for the skeleton planner, the skeleton memo)
// between calls: one instance per thread. A StopCondition may be polled from helper threads of
// the planner (OMPL's PRM), so its predicate must be thread-safe (an atomic, a clock).
#pragma once
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "Eigen/Core"
#include "ilot/planning/cspace_grid.h"
#include "ilot/util/clock.h"

namespace ilot::planning {

enum class PlanStatus {
  kSuccess,
  kInvalidInput,      ///< bad grid (sizes) or start/goal outside it
  kStartInCollision,  ///< start cell is a C-obstacle
  kGoalInCollision,   ///< goal cell is a C-obstacle
  kGoalUnreachable,   ///< no path (for the skeleton planner: on the skeleton at this delta)
  kTimeout,           ///< sampling planners only: no solution within the time limit
  kStopped,           ///< the request's StopCondition became true before a path was found
};
std::string_view PlanStatusName(PlanStatus status);

/// When to give up a Plan() (OMPL's PlannerTerminationCondition): a predicate and/or a
/// deadline, polled by the planners between bounded pieces of work (every few A* expansions,
/// every shortcut chord scan, OMPL's own termination checks). Cheap to poll; the default never
/// stops.
///   std::atomic<uint64_t> maps_seq;  // bumped by every C-space update
///   const uint64_t mine = maps_seq.load();
///   PlanRequest req{.start = s, .goal = g,
///                   .stop = StopCondition([&, mine] { return maps_seq.load() != mine; })
///                               .Or(StopCondition::Deadline(clock, clock.MonotonicNs() +
///                               50'000'000))};
class StopCondition {
 public:
  StopCondition() = default;
  /// Stops once `predicate` returns true (thread-safe, non-blocking, cheap).
  explicit StopCondition(std::function<bool()> predicate) : predicate_(std::move(predicate)) {}
  /// Stops once `clock` (not owned; it must outlive the condition) reaches `deadline_ns` of its
  /// monotonic time.
  static StopCondition Deadline(const util::Clock& clock, int64_t deadline_ns) {
    StopCondition s;
    s.deadline_ns_ = deadline_ns;
    s.clock_ = &clock;
    return s;
  }
  /// Stops when this or `other` does.
  [[nodiscard]] StopCondition Or(StopCondition other) const {
    StopCondition s = other;
    if (deadline_ns_ && (!s.deadline_ns_ || *deadline_ns_ < *s.deadline_ns_)) {
      s.deadline_ns_ = deadline_ns_;
      s.clock_ = clock_;
    }
    if (predicate_) {
      s.predicate_ =
          other.predicate_
              ? std::function<bool()>([a = predicate_, b = other.predicate_] { return a() || b(); })
              : predicate_;
    }
    return s;
  }
  /// True once the plan should stop.
  [[nodiscard]] bool operator()() const {
    return (deadline_ns_ && clock_->MonotonicNs() >= *deadline_ns_) || (predicate_ && predicate_());
  }
  /// True if it can ever stop.
  [[nodiscard]] bool Active() const { return deadline_ns_.has_value() || predicate_ != nullptr; }

 private:
  std::function<bool()> predicate_{};
  std::optional<int64_t> deadline_ns_{};
  const util::Clock* clock_ = nullptr;
};

struct PlanRequest {
  int64_t start = -1;  ///< flat cell index
  int64_t goal = -1;
  StopCondition stop{};  ///< ends the plan early with kStopped; default: never
  /// Times the plan (PlanResult::plan_time_s); not owned. OMPL's own time limits use its clock.
  const util::Clock* clock = &util::RealClock::Instance();
};

struct PlanResult {
  PlanStatus status = PlanStatus::kInvalidInput;
  std::string detail{};          ///< human-readable reason on failure
  std::vector<int64_t> cells{};  ///< path as cells, start first; consecutive cells are neighbours
  std::vector<Eigen::VectorXd> joints{};  ///< path as joint values (cell centres or planner states)
  /// Skeleton planner pulling taut (shortcut_floor > 0): the raw skeleton path's joints (cell
  /// centres), so that a caller who smooths and times paths can keep whichever of the two is
  /// faster once timed (the shortcut's time model is not the final trajectory's). Else empty.
  std::vector<Eigen::VectorXd> raw_joints{};
  double length = 0.0;                ///< weighted cells (see EvaluatePath)
  double min_clearance = 0.0;         ///< min D along the path
  double cumulative_clearance = 0.0;  ///< D_cumul = integral_0^1 D(t) dt
  double plan_time_s = 0.0;           ///< wall time of Plan()
  // Diagnostics.
  std::vector<int64_t> start_ascent{};  ///< grid planners: gradient-ascent chain from the start
  std::vector<int64_t> goal_ascent{};   ///< grid planners: chain from the goal (goal first)
  int64_t expanded = 0;                 ///< grid planners: A* expansions
  int64_t skeleton_evaluations = 0;     ///< skeleton planner: cells evaluated (memo misses)
};

class Planner {
 public:
  virtual ~Planner() = default;
  [[nodiscard]] virtual std::string_view Name() const = 0;
  /// Plans from request.start to request.goal on `grid`. Never throws.
  virtual PlanResult Plan(const CSpaceGrid& grid, const PlanRequest& request) = 0;
};

/// Shared input checks: kInvalidInput, kStartInCollision, kGoalInCollision or kSuccess.
PlanStatus CheckRequest(const CSpaceGrid& grid, const PlanRequest& request, std::string* detail);

/// Fills joints and the path metrics of `result` from result.cells.
void FinishGridPath(const CSpaceGrid& grid, PlanResult& result);

/// Fills cells (dense samples <= 0.5 cell per axis, rounded, consecutive duplicates removed),
/// joints and the path metrics of `result` from the polyline `pts`.
void FinishPolylinePath(const CSpaceGrid& grid, std::span<const CellPoint> pts, PlanResult& result);

/// Pulls a path taut without slowing it down or bringing it closer to obstacles than needed.
/// Time model: each joint moves at up to v(D) = lambda sqrt(min(D, floor)), so a piece of path
/// takes (its largest joint displacement) / v(D). Greedily, from each kept point, jumps to the
/// farthest later point whose straight chord (minimal image on periodic axes) saves >= 0.5 % of
/// the time of the stretch it replaces and keeps, on every cell it touches (ChordMinDistance),
///   D >= min(floor, min D of that stretch);
/// passes from both ends, the faster wins, repeated on the resampled result while it gains.
/// With floor = the clearance at which the speed modulation saturates, (cap / lambda)^2, the
/// chord is never nearer than floor to an obstacle where the stretch was farther, and never
/// slower. floor <= 0 returns `path` unchanged.
/// `stop` is polled once per chord scan; once true, the best path so far is returned (the caller
/// reports kStopped).
std::vector<CellPoint> ShortcutAboveClearance(const CSpaceGrid& grid,
                                              std::span<const CellPoint> path, double floor,
                                              const StopCondition& stop = {});

}  // namespace ilot::planning
