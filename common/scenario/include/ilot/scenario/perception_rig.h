// The perception side of a scenario: a SemanticGrid with the scenario's grid, its ToF cameras
// and LiDARs registered, the background cells loaded from the scenario's background solids,
// fed with SensorBundles (live from CellSimulator or replayed from a rawlog) — the same code
// path for both, so a replay drives perception exactly like the live run.
//   auto rig = PerceptionRig::Create(scenario);
//   for (const SensorBundle& b : sim->Step(0.05)) {
//     absl::StatusOr<std::optional<perception::GridUpdate>> up = (*rig)->Feed(b);
//   }
// Not thread-safe (one Feed at a time), like the grid.
#pragma once
#include <memory>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "ilot/perception/semantic_grid.h"
#include "ilot/scenario/cell_simulator.h"
#include "ilot/scenario/scenario.h"

namespace ilot::scenario {

/// Grid spec of the scenario (its `grid` section).
perception::GridSpec GridSpecOf(const Scenario& scenario);

/// Robot collision shapes as perception bounding capsules (cylinders become capsules, boxes a
/// capsule along their longest axis enclosing them; conservative).
std::vector<perception::Capsule> RobotCapsules(const std::vector<robot::Shape>& shapes_W);

/// Background cells: centres within `inflate_cells` cells of a background solid (default 2.6:
/// surfaces seen at grazing angles thicken by about two cells, see semantic_grid.h).
std::vector<std::uint32_t> BackgroundCells(const Scenario& scenario,
                                           const perception::GridSpec& spec,
                                           double inflate_cells = 2.6);

class PerceptionRig {
 public:
  static absl::StatusOr<std::unique_ptr<PerceptionRig>> Create(
      const Scenario& scenario, perception::GridParams params = {});

  /// Keeps the bundle's joint state; when it holds depth or scan frames, fuses them (with the
  /// registered RGB image for colour, the robot volumes at the latest joint state) and
  /// returns the update; nullopt when there was nothing to fuse. Errors: a frame for a sensor
  /// index the scenario does not have, a kind mismatch, a wrong joint count, or the grid's own
  /// validation (size, time order). The grid is left untouched on error.
  absl::StatusOr<std::optional<perception::GridUpdate>> Feed(const SensorBundle& bundle);

  perception::SemanticGrid& grid() { return *grid_; }
  const perception::SemanticGrid& grid() const { return *grid_; }
  /// Grid camera / LiDAR id of a scenario sensor, -1 for RGB cameras.
  int grid_sensor(int sensor) const { return grid_id_[static_cast<std::size_t>(sensor)]; }

 private:
  explicit PerceptionRig(const Scenario& scenario, perception::GridParams params);

  Scenario scenario_;
  std::unique_ptr<perception::SemanticGrid> grid_;
  std::vector<int> grid_id_;
  std::optional<JointState> joints_;
};

}  // namespace ilot::scenario
