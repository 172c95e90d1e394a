#include "ilot/planning/grid_planners.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <string_view>

#include "absl/strings/str_cat.h"
#include "grid_search.h"

namespace ilot::planning {
namespace internal {

Offsets MakeOffsets(const GridTopology& t, Connectivity connectivity) {
  Offsets o;
  const int rank = t.Rank();
  if (connectivity == Connectivity::kAxis) {
    for (int a = 0; a < rank; ++a) {
      for (int dir = -1; dir <= 1; dir += 2) {
        Coord d{};
        d[a] = dir;
        o.delta.push_back(d);
        o.flat.push_back(dir * t.Stride(a));
        o.cost.push_back(t.Weight(a));
      }
    }
    return o;
  }
  int total = 1;
  for (int a = 0; a < rank; ++a) total *= 3;
  for (int k = 0; k < total; ++k) {
    Coord d{};
    int rem = k;
    bool zero = true;
    int64_t flat = 0;
    for (int a = rank - 1; a >= 0; --a) {
      d[a] = rem % 3 - 1;
      rem /= 3;
      zero = zero && d[a] == 0;
      flat += d[a] * t.Stride(a);
    }
    if (zero) continue;
    o.delta.push_back(d);
    o.flat.push_back(flat);
    o.cost.push_back(std::sqrt(t.SquaredLength(d)));
  }
  return o;
}

void SearchWorkspace::Prepare(const GridTopology& t, Connectivity connectivity) {
  std::vector<int64_t> dims(t.dims().begin(), t.dims().end());
  std::vector<bool> periodic;
  for (int a = 0; a < t.Rank(); ++a) periodic.push_back(t.Periodic(a));
  if (dims == dims_ && periodic == periodic_ && connectivity == connectivity_ &&
      !offsets_.flat.empty()) {
    // Weights may differ with equal dims: refresh costs cheaply.
    offsets_ = MakeOffsets(t, connectivity);
    return;
  }
  dims_ = dims;
  periodic_ = periodic;
  connectivity_ = connectivity;
  offsets_ = MakeOffsets(t, connectivity);
  cells_ = static_cast<size_t>(t.Cells());
  void* nodes = std::calloc(cells_, sizeof(Node));
  if (nodes == nullptr) throw std::bad_alloc();
  node_.reset(static_cast<Node*>(nodes));
  heap_.reserve(4096);
  gen_ = 0;
}

void SearchWorkspace::NewGeneration() {
  if (++gen_ == 0) {  // wrapped: clear the stamps once every 2^32 searches
    for (size_t c = 0; c < cells_; ++c) node_[c].seen = node_[c].closed = node_[c].chain = 0;
    gen_ = 1;
  }
}

double SearchWorkspace::Heuristic(const GridTopology& t, const Coord& a, const Coord& goal) const {
  const Coord d = t.Displacement(a, goal);
  const int rank = t.Rank();
  if (connectivity_ == Connectivity::kAxis) {
    double s = 0.0;
    for (int i = 0; i < rank; ++i) s += std::abs(d[i]) * t.Weight(i);
    return s;
  }
  if (!t.UniformWeights()) return std::sqrt(t.SquaredLength(d));
  // Generalised octile: sorted |d| descending; (d_(k) - d_(k+1)) steps moving k axes at once.
  std::array<int, kMaxDims> m{};
  for (int i = 0; i < rank; ++i) m[i] = std::abs(d[i]);
  for (int i = 1; i < rank; ++i) {  // insertion sort, descending (rank <= 6)
    for (int j = i; j > 0 && m[j - 1] < m[j]; --j) std::swap(m[j - 1], m[j]);
  }
  static constexpr std::array<double, kMaxDims + 1> kSqrt = {
      0.0, 1.0, 1.4142135623730951, 1.7320508075688772, 2.0, 2.23606797749979, 2.449489742783178};
  double h = 0.0;
  for (int k = 1; k <= rank; ++k) {
    const int next = k < rank ? m[k] : 0;
    h += (m[k - 1] - next) * kSqrt[k];
  }
  return h * t.Weight(0);
}

}  // namespace internal

std::vector<int64_t> Neighbours(const GridTopology& topology, int64_t cell,
                                Connectivity connectivity) {
  const internal::Offsets o = internal::MakeOffsets(topology, connectivity);
  std::vector<int64_t> out;
  const Coord c = topology.Coords(cell);
  for (const Coord& d : o.delta) {
    Coord n = c;
    for (int a = 0; a < topology.Rank(); ++a) n[a] += d[a];
    if (!topology.Normalize(n)) continue;
    const int64_t idx = topology.Index(n);
    if (idx != cell && std::find(out.begin(), out.end(), idx) == out.end()) out.push_back(idx);
  }
  return out;
}

namespace {

// Seconds of the request's clock since `t0_ns` (its MonotonicNs()).
double Seconds(const PlanRequest& request, int64_t t0_ns) {
  return request.clock->MsSince(t0_ns) * 1e-3;
}

/// Marks `r` kStopped and drops its path (the diagnostics counters stay).
void Stop(PlanResult& r, const char* where) {
  r.status = PlanStatus::kStopped;
  r.detail = absl::StrCat("stop condition true ", where);
  r.cells.clear();
  r.joints.clear();
  r.raw_joints.clear();
}

// Ascent from both ends to `target`, then A* over admit() or the chains.
template <typename Target, typename Admit>
PlanResult PlanGrid(const CSpaceGrid& grid, const PlanRequest& req,
                    const GridPlannerOptions& options, internal::SearchWorkspace& ws,
                    Target&& target, Admit&& admit) {
  PlanResult r;
  const GridTopology& t = grid.topology;
  ws.Prepare(t, options.connectivity);
  ws.NewGeneration();
  if (req.start == req.goal) {
    r.status = PlanStatus::kSuccess;
    r.cells = {req.start};
    return r;
  }
  if (!internal::Ascend(t, grid.distance, req.start, target, options.max_ascent_steps,
                        r.start_ascent)) {
    r.status = PlanStatus::kGoalUnreachable;
    r.detail = "gradient ascent from the start ends off the skeleton / clearance region";
    return r;
  }
  if (!internal::Ascend(t, grid.distance, req.goal, target, options.max_ascent_steps,
                        r.goal_ascent)) {
    r.status = PlanStatus::kGoalUnreachable;
    r.detail = "gradient ascent from the goal ends off the skeleton / clearance region";
    return r;
  }
  for (const int64_t c : r.start_ascent) ws.MarkChain(c);
  for (const int64_t c : r.goal_ascent) ws.MarkChain(c);
  auto admitted = [&](int64_t c) { return ws.InChain(c) || admit(c); };
  switch (ws.AStar(t, req.start, req.goal, admitted, req.stop, r.cells, r.expanded)) {
    case internal::SearchOutcome::kFound:
      r.status = PlanStatus::kSuccess;
      return r;
    case internal::SearchOutcome::kExhausted:
      r.status = PlanStatus::kGoalUnreachable;
      r.detail = "no path between the ascent ends over the admitted cells";
      return r;
    case internal::SearchOutcome::kStopped:
      break;
  }
  Stop(r, "during the search");
  return r;
}

}  // namespace

SkeletonAStar::SkeletonAStar(GridPlannerOptions options)
    : options_(options), ws_(std::make_unique<internal::SearchWorkspace>()) {}
SkeletonAStar::~SkeletonAStar() = default;

PlanResult SkeletonAStar::Plan(const CSpaceGrid& grid, const PlanRequest& request) {
  const int64_t t0 = request.clock->MonotonicNs();
  PlanResult r;
  r.status = CheckRequest(grid, request, &r.detail);
  if (r.status != PlanStatus::kSuccess) {
    r.plan_time_s = Seconds(request, t0);
    return r;
  }
  if (request.stop()) {
    Stop(r, "before planning");
    r.plan_time_s = Seconds(request, t0);
    return r;
  }
  last_update_ = {};
  last_rebuilt_ = false;
  bool same = dma_.has_value() && dma_->topology().dims() == grid.topology.dims();
  for (int a = 0; same && a < grid.topology.Rank(); ++a) {
    same = dma_->topology().Periodic(a) == grid.topology.Periodic(a) &&
           dma_->topology().Weight(a) == grid.topology.Weight(a);
  }
  if (same) {
    auto st = dma_->Update(grid.distance, grid.nearest);
    if (!st.ok()) {
      r.status = PlanStatus::kInvalidInput;
      r.detail = std::string(st.status().message());
      return r;
    }
    last_update_ = *st;
  } else {
    auto dma = skeleton::DeltaMedialAxis::Create(grid.topology, grid.distance, grid.nearest,
                                                 options_.skeleton);
    if (!dma.ok()) {
      r.status = PlanStatus::kInvalidInput;
      r.detail = std::string(dma.status().message());
      return r;
    }
    dma_.emplace(*std::move(dma));
    last_rebuilt_ = true;
  }
  dma_->ResetCounters();
  skeleton::DeltaMedialAxis& dma = *dma_;
  auto on_skeleton = [&dma](int64_t c) { return dma.IsSkeleton(c); };
  r = PlanGrid(grid, request, options_, *ws_, on_skeleton, on_skeleton);
  if (r.status == PlanStatus::kGoalUnreachable) {
    r.detail += absl::StrCat(" (delta-skeleton, delta = ", options_.skeleton.delta, ")");
  }
  r.skeleton_evaluations = dma.evaluations();
  if (r.status == PlanStatus::kSuccess) {
    if (options_.shortcut_floor > 0.0) {
      std::vector<CellPoint> pts(r.cells.size());
      r.raw_joints.clear();
      for (size_t i = 0; i < r.cells.size(); ++i) {
        const Coord c = grid.topology.Coords(r.cells[i]);
        for (int a = 0; a < grid.topology.Rank(); ++a) pts[i][a] = c[a];
        r.raw_joints.push_back(grid.JointsOf(pts[i]));
      }
      FinishPolylinePath(
          grid, ShortcutAboveClearance(grid, pts, options_.shortcut_floor, request.stop), r);
      if (request.stop()) Stop(r, "while pulling the path taut");
    } else {
      FinishGridPath(grid, r);
    }
  }
  r.plan_time_s = Seconds(request, t0);
  return r;
}

InflatedAStar::InflatedAStar(GridPlannerOptions options)
    : options_(options), ws_(std::make_unique<internal::SearchWorkspace>()) {}
InflatedAStar::~InflatedAStar() = default;

PlanResult InflatedAStar::Plan(const CSpaceGrid& grid, const PlanRequest& request) {
  const int64_t t0 = request.clock->MonotonicNs();
  PlanResult r;
  r.status = CheckRequest(grid, request, &r.detail);
  if (r.status != PlanStatus::kSuccess) {
    r.plan_time_s = Seconds(request, t0);
    return r;
  }
  if (request.stop()) {
    Stop(r, "before planning");
    r.plan_time_s = Seconds(request, t0);
    return r;
  }
  const float delta = static_cast<float>(options_.skeleton.delta);
  auto clear = [&grid, delta](int64_t c) { return grid.distance[c] > delta; };
  r = PlanGrid(grid, request, options_, *ws_, clear, clear);
  if (r.status == PlanStatus::kGoalUnreachable) {
    r.detail += absl::StrCat(" (obstacles inflated by ", options_.skeleton.delta, ")");
  }
  if (r.status == PlanStatus::kSuccess) FinishGridPath(grid, r);
  r.plan_time_s = Seconds(request, t0);
  return r;
}

}  // namespace ilot::planning
