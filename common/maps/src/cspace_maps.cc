#include "ilot/maps/cspace_maps.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "absl/strings/str_cat.h"
#include "ilot/edt/edt.h"

namespace ilot::maps {

absl::StatusOr<CSpaceMaps> EmptyMaps(const robot::RobotModel& robot) {
  std::vector<int> dims;
  std::vector<bool> periodic;
  CSpaceMaps m;
  for (const robot::CSpaceAxis& a : robot.axes()) {
    dims.push_back(a.cells);
    periodic.push_back(a.periodic);
    m.grid.origin.push_back(a.min + 0.5 * a.step);
    m.grid.resolution.push_back(a.step);
  }
  auto topo = planning::GridTopology::Create(dims, periodic);
  if (!topo.ok()) return topo.status();
  m.grid.topology = *std::move(topo);
  const auto n = static_cast<size_t>(m.grid.topology.Cells());
  const float inf = std::numeric_limits<float>::infinity();
  m.grid.occupancy.assign(n, 0);
  m.grid.distance.assign(n, inf);
  m.grid.nearest.assign(n, -1);
  m.dist_obstacle.assign(n, inf);
  m.dist_human.assign(n, inf);
  m.nearest_obstacle.assign(n, -1);
  m.nearest_human.assign(n, -1);
  // Joint limits are walls: the outermost cell of every non-periodic axis.
  m.walls.assign(n, 0);
  m.with_walls.assign(n, 0);
  for (size_t c = 0; c < n; ++c) {
    size_t rem = c;
    for (int a = static_cast<int>(dims.size()) - 1; a >= 0; --a) {
      const size_t len = static_cast<size_t>(dims[static_cast<size_t>(a)]);
      const size_t i = rem % len;
      rem /= len;
      if (!periodic[static_cast<size_t>(a)] && (i == 0 || i + 1 == len)) m.walls[c] = 1;
    }
  }
  return m;
}

absl::Status UpdateMaps(std::span<const uint8_t> obstacle, std::span<const uint8_t> human,
                        float k_h, CSpaceMaps& m, int threads) {
  const size_t n = m.grid.occupancy.size();
  if (obstacle.size() != n || human.size() != n) {
    return absl::InvalidArgumentError(absl::StrCat("C-space grids of ", obstacle.size(), " / ",
                                                   human.size(), " cells, planning grid ", n));
  }
  edt::GridShape shape{.dims = m.grid.topology.dims(), .periodic = {}};
  for (int a = 0; a < m.grid.topology.Rank(); ++a)
    shape.periodic.push_back(m.grid.topology.Periodic(a));
  const edt::AdaptiveMaps out{.dist = m.dist_obstacle,
                              .dist_human = m.dist_human,
                              .adapt = m.grid.distance,
                              .nearest = m.nearest_obstacle,
                              .nearest_human = m.nearest_human};
  for (size_t c = 0; c < n; ++c) m.with_walls[c] = obstacle[c] | m.walls[c];
  if (auto st = edt::AdaptiveDistance(shape, m.with_walls, human, k_h, out, {.threads = threads});
      !st.ok()) {
    return st;
  }
  for (size_t c = 0; c < n; ++c) {
    m.grid.occupancy[c] = (obstacle[c] | human[c]) != 0 ? 1 : 0;
    m.grid.nearest[c] =
        m.dist_obstacle[c] * k_h <= m.dist_human[c] ? m.nearest_obstacle[c] : m.nearest_human[c];
  }
  return absl::OkStatus();
}

std::vector<double> Periods(const robot::RobotModel& robot) {
  std::vector<double> p;
  for (const robot::CSpaceAxis& a : robot.axes())
    p.push_back(a.periodic ? 2 * std::numbers::pi : 0.0);
  return p;
}

trajectory::Path Densify(const planning::CSpaceGrid& grid, const trajectory::Path& path,
                         double max_cells) {
  trajectory::Path out;
  if (path.empty()) return out;
  const int rank = grid.topology.Rank();
  std::vector<double> period(static_cast<size_t>(rank), 0.0);
  for (int a = 0; a < rank; ++a) {
    const double res = grid.resolution.empty() ? 1.0 : grid.resolution[static_cast<size_t>(a)];
    if (grid.topology.Periodic(a)) period[static_cast<size_t>(a)] = res * grid.topology.Dim(a);
  }
  out.push_back(path[0]);
  for (size_t i = 1; i < path.size(); ++i) {
    const Eigen::VectorXd d = trajectory::Diff(path[i - 1], path[i], period);
    double steps = 0;
    for (int a = 0; a < rank; ++a) {
      const double res = grid.resolution.empty() ? 1.0 : grid.resolution[static_cast<size_t>(a)];
      steps = std::max(steps, std::abs(d[a]) / res / max_cells);
    }
    const int k = std::max(1, static_cast<int>(std::ceil(steps - 1e-9)));
    const Eigen::VectorXd base = out.back();
    for (int s = 1; s <= k; ++s) out.push_back(base + d * (static_cast<double>(s) / k));
  }
  return out;
}

int64_t NearestClearCell(const planning::CSpaceGrid& grid, int64_t cell, double min_d) {
  const auto& t = grid.topology;
  if (cell < 0 || cell >= t.Cells()) return -1;
  std::vector<uint8_t> seen(static_cast<size_t>(t.Cells()), 0);
  std::vector<int64_t> queue{cell};
  seen[static_cast<size_t>(cell)] = 1;
  for (size_t head = 0; head < queue.size(); ++head) {
    const int64_t c = queue[head];
    if (static_cast<double>(grid.distance[static_cast<size_t>(c)]) > min_d) return c;
    for (int a = 0; a < t.Rank(); ++a) {
      for (int dir : {-1, 1}) {
        const int64_t n = t.Step(c, a, dir);
        if (n >= 0 && !seen[static_cast<size_t>(n)]) {
          seen[static_cast<size_t>(n)] = 1;
          queue.push_back(n);
        }
      }
    }
  }
  return -1;
}

}  // namespace ilot::maps
