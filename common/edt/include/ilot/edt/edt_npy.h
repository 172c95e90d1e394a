// The distance transform of a NumPy grid file: the logic behind `ilotctl edt`, kept in the
// library so it is unit-tested without the CLI.
//
//   ilot::edt::NpyDistanceRequest req{.in = "grid.npy", .out = "dist.npy", .periodic = "0,0,1,0"};
//   absl::Status st = ilot::edt::DistanceNpyFile(req);
#pragma once
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "ilot/edt/edt.h"

namespace ilot::edt {

struct NpyDistanceRequest {
  std::string in{};        ///< N-D uint8 or bool .npy, nonzero = obstacle
  std::string out{};       ///< written as float32 distances (weighted cell units), 0 on obstacles
  std::string weights{};   ///< "w1,w2,..." one per axis, or empty (all 1)
  std::string periodic{};  ///< "0,0,1,..." one per axis, or empty (none wraps)
  Options options{};
};

/// Parses "1,2.5,0.5" (one positive weight per axis).
absl::StatusOr<std::vector<float>> ParseWeights(const std::string& csv);
/// Parses "0,1,0" (0/1 or false/true per axis).
absl::StatusOr<std::vector<bool>> ParsePeriodic(const std::string& csv);

/// Reads `in`, computes the distance map and writes `out`.
/// @returns InvalidArgument for a wrong dtype, Fortran order, > 6 dims, an empty or obstacle-free
/// grid, or weights/periodic flags not matching the rank; NotFound if `in` is missing.
absl::Status DistanceNpyFile(const NpyDistanceRequest& request);

}  // namespace ilot::edt
