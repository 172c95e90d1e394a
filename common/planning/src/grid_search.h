// Internal: flat-array A* and gradient ascent over a GridTopology, shared by the grid planners.
// No per-node allocation: generation-stamped arrays sized once per grid, a reserved binary heap.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <functional>
#include <memory>
#include <new>
#include <vector>

#include "ilot/planning/grid_planners.h"

namespace ilot::planning::internal {

struct Offsets {
  std::vector<Coord> delta;
  std::vector<int64_t> flat;
  std::vector<double> cost;
};

Offsets MakeOffsets(const GridTopology& t, Connectivity connectivity);

enum class SearchOutcome { kFound, kExhausted, kStopped };
/// Expansions between two polls of the stop condition (an expansion is <= 3^N - 1 admissions).
inline constexpr int64_t kStopPollEvery = 8;

class SearchWorkspace {
 public:
  void Prepare(const GridTopology& t, Connectivity connectivity);
  /// Starts a new search generation (O(1) unless the generation counter wraps).
  void NewGeneration();

  const Offsets& offsets() const { return offsets_; }
  Connectivity connectivity() const { return connectivity_; }
  void MarkChain(int64_t c) { node_[c].chain = gen_; }
  bool InChain(int64_t c) const { return node_[c].chain == gen_; }

  /// A* from start to goal over cells with admit(c) true (start and goal must be admitted),
  /// polling `stop` before the first and every kStopPollEvery-th expansion. Fills `path`
  /// (start first) when the goal is found.
  template <typename Admit>
  SearchOutcome AStar(const GridTopology& t, int64_t start, int64_t goal, Admit&& admit,
                      const StopCondition& stop, std::vector<int64_t>& path, int64_t& expanded);

 private:
  double Heuristic(const GridTopology& t, const Coord& a, const Coord& goal) const;

  std::vector<int64_t> dims_;
  std::vector<bool> periodic_;
  Connectivity connectivity_ = Connectivity::kFull;
  Offsets offsets_;
  // One record per cell of the whole grid, of which a search touches only a few cells: one
  // array (a visited cell touches one page, not five) from calloc (fresh zero pages are faulted
  // in only where touched), so a fresh workspace costs no pass over the grid. g and parent are
  // valid only where the generation stamps say they were written.
  struct Node {
    double g;
    int32_t parent;
    uint32_t seen, closed, chain;  ///< generation stamps
  };
  struct FreeDeleter {
    void operator()(void* p) const { std::free(p); }
  };
  size_t cells_ = 0;
  std::unique_ptr<Node[], FreeDeleter> node_;
  std::vector<std::pair<double, int32_t>> heap_;
  uint32_t gen_ = 0;
};

template <typename Admit>
SearchOutcome SearchWorkspace::AStar(const GridTopology& t, int64_t start, int64_t goal,
                                     Admit&& admit, const StopCondition& stop,
                                     std::vector<int64_t>& path, int64_t& expanded) {
  path.clear();
  const Coord goal_c = t.Coords(goal);
  const int rank = t.Rank();
  auto cmp = [](const std::pair<double, int32_t>& a, const std::pair<double, int32_t>& b) {
    return a.first > b.first;
  };
  heap_.clear();
  node_[start].g = 0.0;
  node_[start].parent = -1;
  node_[start].seen = gen_;
  heap_.emplace_back(Heuristic(t, t.Coords(start), goal_c), static_cast<int32_t>(start));
  const bool polls = stop.Active();
  int64_t since_poll = kStopPollEvery - 1;  // the first expansion polls
  while (!heap_.empty()) {
    std::pop_heap(heap_.begin(), heap_.end(), cmp);
    const int64_t cur = heap_.back().second;
    heap_.pop_back();
    if (node_[cur].closed == gen_) continue;
    if (polls && ++since_poll >= kStopPollEvery) {
      since_poll = 0;
      if (stop()) return SearchOutcome::kStopped;
    }
    node_[cur].closed = gen_;
    ++expanded;
    if (cur == goal) {
      for (int64_t c = goal; c >= 0; c = node_[c].parent) path.push_back(c);
      std::reverse(path.begin(), path.end());
      return SearchOutcome::kFound;
    }
    const Coord cc = t.Coords(cur);
    bool interior = true;
    for (int a = 0; a < rank; ++a) interior = interior && cc[a] > 0 && cc[a] + 1 < t.Dim(a);
    const double gc = node_[cur].g;
    for (size_t k = 0; k < offsets_.flat.size(); ++k) {
      int64_t nb;
      if (interior) {
        nb = cur + offsets_.flat[k];
      } else {
        Coord n = cc;
        for (int a = 0; a < rank; ++a) n[a] += offsets_.delta[k][a];
        if (!t.Normalize(n)) continue;
        nb = t.Index(n);
        if (nb == cur) continue;  // a periodic axis of size <= 2
      }
      Node& nn = node_[nb];
      if (nn.closed == gen_) continue;
      const double ng = gc + offsets_.cost[k];
      if (nn.seen == gen_ && nn.g <= ng) continue;
      if (!admit(nb)) continue;
      nn.seen = gen_;
      nn.g = ng;
      nn.parent = static_cast<int32_t>(cur);
      heap_.emplace_back(ng + Heuristic(t, t.Coords(nb), goal_c), static_cast<int32_t>(nb));
      std::push_heap(heap_.begin(), heap_.end(), cmp);
    }
  }
  return SearchOutcome::kExhausted;
}

/// Gradient ascent on D over the axis neighbours until target(c); chain starts with `start`.
/// @returns false on a strict local maximum of D off the target or after max_steps.
template <typename Target>
bool Ascend(const GridTopology& t, std::span<const float> distance, int64_t start, Target&& target,
            int max_steps, std::vector<int64_t>& chain) {
  chain.clear();
  chain.push_back(start);
  int64_t cur = start;
  for (int step = 0; step <= max_steps; ++step) {
    if (target(cur)) return true;
    int64_t best = -1;
    float best_d = -1.0F;
    for (int axis = 0; axis < t.Rank(); ++axis) {
      for (int dir = -1; dir <= 1; dir += 2) {
        const int64_t nb = t.Step(cur, axis, dir);
        if (nb < 0 || distance[nb] <= best_d) continue;
        if (std::find(chain.begin(), chain.end(), nb) != chain.end()) continue;
        best = nb;
        best_d = distance[nb];
      }
    }
    if (best < 0 || best_d < distance[cur]) return false;
    chain.push_back(best);
    cur = best;
  }
  return false;
}

}  // namespace ilot::planning::internal
