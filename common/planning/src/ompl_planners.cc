#include "ilot/planning/ompl_planners.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <numbers>

#include "absl/strings/str_cat.h"
#include "ompl/base/MotionValidator.h"
#include "ompl/base/PlannerTerminationCondition.h"
#include "ompl/base/ProblemDefinition.h"
#include "ompl/base/ScopedState.h"
#include "ompl/base/SpaceInformation.h"
#include "ompl/base/spaces/RealVectorStateSpace.h"
#include "ompl/base/spaces/SO2StateSpace.h"
#include "ompl/geometric/PathGeometric.h"
#include "ompl/geometric/PathSimplifier.h"
#include "ompl/geometric/planners/prm/PRM.h"
#include "ompl/geometric/planners/rrt/RRTConnect.h"
#include "ompl/util/Console.h"
#include "ompl/util/RandomNumbers.h"

namespace ilot::planning {
namespace {

namespace ob = ompl::base;
namespace og = ompl::geometric;
constexpr double kPi = std::numbers::pi;

// Conversion between OMPL states and cell coordinates for either space layout.
class StateCodec {
 public:
  StateCodec(const GridTopology& t, bool compound) : t_(t), compound_(compound) {}

  ob::StateSpacePtr MakeSpace() const {
    const int rank = t_.Rank();
    if (!compound_) {
      auto space = std::make_shared<ob::RealVectorStateSpace>(rank);
      ob::RealVectorBounds b(rank);
      for (int a = 0; a < rank; ++a) {
        b.setLow(a, 0.0);
        b.setHigh(a, std::max(1e-9, t_.Dim(a) - 1.0));
      }
      space->setBounds(b);
      return space;
    }
    auto space = std::make_shared<ob::CompoundStateSpace>();
    for (int a = 0; a < rank; ++a) {
      if (t_.Periodic(a)) {
        space->addSubspace(std::make_shared<ob::SO2StateSpace>(),
                           t_.Weight(a) * t_.Dim(a) / (2.0 * kPi));
      } else {
        auto s = std::make_shared<ob::RealVectorStateSpace>(1);
        s->setBounds(0.0, std::max(1e-9, t_.Dim(a) - 1.0));
        space->addSubspace(s, t_.Weight(a));
      }
    }
    space->lock();
    return space;
  }

  CellPoint ToCoords(const ob::State* s) const {
    CellPoint u{};
    const int rank = t_.Rank();
    if (!compound_) {
      const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
      for (int a = 0; a < rank; ++a) u[a] = v->values[a];
      return u;
    }
    const auto* c = s->as<ob::CompoundState>();
    for (int a = 0; a < rank; ++a) {
      if (t_.Periodic(a)) {
        const double th = c->as<ob::SO2StateSpace::StateType>(a)->value;
        u[a] = (th + kPi) * t_.Dim(a) / (2.0 * kPi);
      } else {
        u[a] = c->as<ob::RealVectorStateSpace::StateType>(a)->values[0];
      }
    }
    return u;
  }

  void FromCoords(const CellPoint& u, ob::State* s) const {
    const int rank = t_.Rank();
    if (!compound_) {
      auto* v = s->as<ob::RealVectorStateSpace::StateType>();
      for (int a = 0; a < rank; ++a) v->values[a] = u[a];
      return;
    }
    auto* c = s->as<ob::CompoundState>();
    for (int a = 0; a < rank; ++a) {
      if (t_.Periodic(a)) {
        double th = u[a] * 2.0 * kPi / t_.Dim(a) - kPi;
        th = std::remainder(th, 2.0 * kPi);
        c->as<ob::SO2StateSpace::StateType>(a)->value = th;
      } else {
        c->as<ob::RealVectorStateSpace::StateType>(a)->values[0] = u[a];
      }
    }
  }

 private:
  const GridTopology& t_;
  bool compound_;
};

class GridValidity final : public ob::StateValidityChecker {
 public:
  GridValidity(const ob::SpaceInformationPtr& si, const CSpaceGrid& grid, const StateCodec& codec,
               double min_clearance)
      : ob::StateValidityChecker(si), grid_(grid), codec_(codec), min_clearance_(min_clearance) {
    specs_.clearanceComputationType = ob::StateValidityCheckerSpecs::EXACT;
  }
  bool isValid(const ob::State* s) const override {
    const int64_t c = grid_.CellOf(codec_.ToCoords(s));
    return c >= 0 && grid_.occupancy[c] == 0 &&
           static_cast<double>(grid_.distance[c]) > min_clearance_;
  }
  double clearance(const ob::State* s) const override {
    return grid_.DistanceAt(codec_.ToCoords(s));
  }

 private:
  const CSpaceGrid& grid_;
  const StateCodec& codec_;
  double min_clearance_;
};

// Motions are valid iff every cell the straight segment touches has D > min_clearance
// (ChordMinDistance: exact, no corner of an obstacle cell is cut between samples).
class GridMotionValidator final : public ob::MotionValidator {
 public:
  GridMotionValidator(const ob::SpaceInformationPtr& si, const CSpaceGrid& grid,
                      const StateCodec& codec, double min_clearance)
      : ob::MotionValidator(si), grid_(grid), codec_(codec), min_clearance_(min_clearance) {}
  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const bool ok = si_->isValid(s2) && Clear(codec_.ToCoords(s1), codec_.ToCoords(s2));
    (ok ? valid_ : invalid_)++;
    return ok;
  }
  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    if (checkMotion(s1, s2)) return true;
    // The last valid point: sub-segments of <= 0.25 cell from s1, first failing one.
    const CellPoint a = codec_.ToCoords(s1), b = codec_.ToCoords(s2);
    double disp[kMaxDims] = {};
    grid_.topology.Displacement(a.data(), b.data(), disp);
    double span = 0.0;
    for (int k = 0; k < grid_.topology.Rank(); ++k) span = std::max(span, std::abs(disp[k]));
    const int n = std::max(1, static_cast<int>(std::ceil(span / 0.25)));
    CellPoint prev = a;
    double t_ok = 0.0;
    for (int i = 1; i <= n; ++i) {
      CellPoint p{};
      for (int k = 0; k < grid_.topology.Rank(); ++k) p[k] = a[k] + disp[k] * i / n;
      if (!Clear(prev, p)) break;
      prev = p;
      t_ok = static_cast<double>(i) / n;
    }
    if (last_valid.first != nullptr)
      si_->getStateSpace()->interpolate(s1, s2, t_ok, last_valid.first);
    last_valid.second = t_ok;
    return false;
  }

 private:
  bool Clear(const CellPoint& a, const CellPoint& b) const {
    const double stop = std::nextafter(min_clearance_, std::numeric_limits<double>::infinity());
    return ChordMinDistance(grid_, a, b, stop) > min_clearance_;
  }
  const CSpaceGrid& grid_;
  const StateCodec& codec_;
  double min_clearance_;
};

void SeedOnce(uint32_t seed) {
  static std::once_flag once;
  std::call_once(once, [seed] {
    ompl::msg::setLogLevel(ompl::msg::LOG_ERROR);
    ompl::RNG::setSeed(seed);
  });
}

}  // namespace

OmplPlanner::OmplPlanner(OmplPlannerOptions options) : options_(options) { SeedOnce(options.seed); }

std::string_view OmplPlanner::Name() const {
  return options_.algorithm == OmplAlgorithm::kPrm ? "ompl_prm" : "ompl_rrt_connect";
}

PlanResult OmplPlanner::Plan(const CSpaceGrid& grid, const PlanRequest& request) {
  const int64_t t0 = request.clock->MonotonicNs();
  PlanResult r;
  auto finish = [&](PlanResult& res) {
    res.plan_time_s = request.clock->MsSince(t0) * 1e-3;
    return res;
  };
  r.status = CheckRequest(grid, request, &r.detail);
  if (r.status != PlanStatus::kSuccess) return finish(r);
  auto stopped = [&](PlanResult& res) {
    res.status = PlanStatus::kStopped;
    res.detail = absl::StrCat(std::string(Name()), ": stop condition true");
    res.cells.clear();
    res.joints.clear();
    return finish(res);
  };
  if (request.stop()) return stopped(r);
  const GridTopology& t = grid.topology;
  if (static_cast<double>(grid.distance[request.start]) <= options_.min_clearance ||
      static_cast<double>(grid.distance[request.goal]) <= options_.min_clearance) {
    r.status = PlanStatus::kGoalUnreachable;
    r.detail = "start or goal clearance below min_clearance";
    return finish(r);
  }
  if (request.start == request.goal) {
    r.cells = {request.start};
    FinishGridPath(grid, r);
    return finish(r);
  }
  bool compound = !t.UniformWeights();
  for (int a = 0; a < t.Rank(); ++a) compound = compound || t.Periodic(a);
  const StateCodec codec(t, compound);
  auto si = std::make_shared<ob::SpaceInformation>(codec.MakeSpace());
  si->setStateValidityChecker(
      std::make_shared<GridValidity>(si, grid, codec, options_.min_clearance));
  si->setMotionValidator(
      std::make_shared<GridMotionValidator>(si, grid, codec, options_.min_clearance));
  si->setup();

  auto to_cell_point = [&](int64_t cell) {
    const Coord c = t.Coords(cell);
    CellPoint u{};
    for (int a = 0; a < t.Rank(); ++a) u[a] = c[a];
    return u;
  };
  ob::ScopedState<> start(si), goal(si);
  codec.FromCoords(to_cell_point(request.start), start.get());
  codec.FromCoords(to_cell_point(request.goal), goal.get());
  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  pdef->setStartAndGoalStates(start, goal);

  ob::PlannerPtr planner;
  if (options_.algorithm == OmplAlgorithm::kPrm) {
    planner = std::make_shared<og::PRM>(si);
  } else {
    planner = std::make_shared<og::RRTConnect>(si);
  }
  planner->setProblemDefinition(pdef);
  planner->setup();
  // OMPL polls the termination condition in its loops (PRM also from its solution thread).
  const StopCondition& stop = request.stop;
  const ob::PlannerStatus st =
      stop.Active() ? planner->solve(ob::plannerOrTerminationCondition(
                          ob::timedPlannerTerminationCondition(
                              options_.time_limit_s, std::min(options_.time_limit_s / 100.0, 0.1)),
                          ob::PlannerTerminationCondition([&stop] { return stop(); })))
                    : planner->solve(options_.time_limit_s);
  if (st != ob::PlannerStatus::EXACT_SOLUTION || !pdef->hasExactSolution()) {
    if (stop()) return stopped(r);
    r.status = PlanStatus::kTimeout;
    r.detail = absl::StrCat(std::string(Name()), ": ", st.asString(), " after ",
                            options_.time_limit_s, " s");
    return finish(r);
  }
  og::PathGeometric path = *pdef->getSolutionPath()->as<og::PathGeometric>();
  if (stop()) return stopped(r);
  if (options_.simplify) og::PathSimplifier(si).simplifyMax(path);

  std::vector<CellPoint> pts;
  for (size_t i = 0; i < path.getStateCount(); ++i) pts.push_back(codec.ToCoords(path.getState(i)));
  // Exact start and goal cell centres at the ends.
  pts.front() = to_cell_point(request.start);
  pts.back() = to_cell_point(request.goal);
  FinishPolylinePath(grid, pts, r);
  r.status = PlanStatus::kSuccess;
  return finish(r);
}

}  // namespace ilot::planning
