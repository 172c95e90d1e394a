// Brute-force reference for the LUT: for one workspace cell, test every C-cell's representative
// configuration (its centre) with forward kinematics and an exact primitive-vs-cube collision
// test (FCL, independent of the analytic solver). Slow; for tests and accuracy benchmarks.
//   BruteForce ref(robot, grid, {}); std::vector<uint8_t> hit = ref.Colliding(cell);
#pragma once
#include <cstdint>
#include <vector>

#include "ilot/grid/workspace_grid.h"
#include "ilot/lut/cell_projector.h"
#include "ilot/robot/robot_model.h"

namespace ilot::lut {

class BruteForce {
 public:
  BruteForce(const robot::RobotModel& robot, const grid::WorkspaceGrid& grid, BodySelection bodies);
  ~BruteForce();
  BruteForce(const BruteForce&) = delete;
  BruteForce& operator=(const BruteForce&) = delete;
  /// One byte per flat C-cell: 1 if the robot at the C-cell's centre intersects the cube.
  [[nodiscard]] std::vector<uint8_t> Colliding(int64_t cell) const;

 private:
  struct Impl;
  Impl* impl_;
};

struct Accuracy {
  uint64_t lut_cells = 0;       ///< C-cells the LUT marks, summed over the sampled cells
  uint64_t true_cells = 0;      ///< C-cells brute force marks
  uint64_t missing = 0;         ///< brute force yes, LUT no (must be 0)
  uint64_t false_positive = 0;  ///< LUT yes, brute force no
  [[nodiscard]] double FalsePositiveShare() const {
    return lut_cells == 0 ? 0.0
                          : static_cast<double>(false_positive) / static_cast<double>(lut_cells);
  }
};

/// Compares `runs` (a LUT entry) against the brute-force bitmap of the same cell.
void Compare(const std::vector<Run>& runs, const std::vector<uint8_t>& truth, Accuracy& acc);

}  // namespace ilot::lut
