// Internal: flat-array A* and gradient ascent over a GridTopology, shared by the grid planners.
// No per-node allocation: generation-stamped arrays sized once per grid, a reserved binary heap.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <vector>

#include "ilot/planning/grid_planners.h"

namespace ilot::planning::internal {

struct Offsets {
  std::vector<Coord> delta;
  std::vector<int64_t> flat;
  std::vector<double> cost;
};

Offsets MakeOffsets(const GridTopology& t, Connectivity connectivity);

class SearchWorkspace {
 public:
  void Prepare(const GridTopology& t, Connectivity connectivity);
  /// Starts a new search generation (O(1) unless the generation counter wraps).
  void NewGeneration();

  const Offsets& offsets() const { return offsets_; }
  Connectivity connectivity() const { return connectivity_; }
  void MarkChain(int64_t c) { chain_[c] = gen_; }
  bool InChain(int64_t c) const { return chain_[c] == gen_; }

  /// A* from start to goal over cells with admit(c) true (start and goal must be admitted).
  /// Fills `path` (start first). @returns false if the goal is unreachable.
  template <typename Admit>
  bool AStar(const GridTopology& t, int64_t start, int64_t goal, Admit&& admit,
             std::vector<int64_t>& path, int64_t& expanded);

 private:
  double Heuristic(const GridTopology& t, const Coord& a, const Coord& goal) const;

  std::vector<int64_t> dims_;
  std::vector<bool> periodic_;
  Connectivity connectivity_ = Connectivity::kFull;
  Offsets offsets_;
  std::vector<double> g_;
  std::vector<int32_t> parent_;
  std::vector<uint32_t> seen_;
  std::vector<uint32_t> closed_;
  std::vector<uint32_t> chain_;
  std::vector<std::pair<double, int32_t>> heap_;
  uint32_t gen_ = 0;
};

template <typename Admit>
bool SearchWorkspace::AStar(const GridTopology& t, int64_t start, int64_t goal, Admit&& admit,
                            std::vector<int64_t>& path, int64_t& expanded) {
  path.clear();
  const Coord goal_c = t.Coords(goal);
  const int rank = t.Rank();
  auto cmp = [](const std::pair<double, int32_t>& a, const std::pair<double, int32_t>& b) {
    return a.first > b.first;
  };
  heap_.clear();
  g_[start] = 0.0;
  parent_[start] = -1;
  seen_[start] = gen_;
  heap_.emplace_back(Heuristic(t, t.Coords(start), goal_c), static_cast<int32_t>(start));
  while (!heap_.empty()) {
    std::pop_heap(heap_.begin(), heap_.end(), cmp);
    const int64_t cur = heap_.back().second;
    heap_.pop_back();
    if (closed_[cur] == gen_) continue;
    closed_[cur] = gen_;
    ++expanded;
    if (cur == goal) {
      for (int64_t c = goal; c >= 0; c = parent_[c]) path.push_back(c);
      std::reverse(path.begin(), path.end());
      return true;
    }
    const Coord cc = t.Coords(cur);
    bool interior = true;
    for (int a = 0; a < rank; ++a) interior = interior && cc[a] > 0 && cc[a] + 1 < t.Dim(a);
    const double gc = g_[cur];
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
      if (closed_[nb] == gen_) continue;
      const double ng = gc + offsets_.cost[k];
      if (seen_[nb] == gen_ && g_[nb] <= ng) continue;
      if (!admit(nb)) continue;
      seen_[nb] = gen_;
      g_[nb] = ng;
      parent_[nb] = static_cast<int32_t>(cur);
      heap_.emplace_back(ng + Heuristic(t, t.Coords(nb), goal_c), static_cast<int32_t>(nb));
      std::push_heap(heap_.begin(), heap_.end(), cmp);
    }
  }
  return false;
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
