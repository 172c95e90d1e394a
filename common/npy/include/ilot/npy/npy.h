// Reading and writing NumPy .npy files (format versions 1.0, 2.0 and 3.0), so grids move between
// ilot tools and Python without a conversion step.
//
//   ASSIGN_OR_RETURN(ilot::npy::NpyArray a, ilot::npy::ReadNpy("grid.npy"));
//   // a.dtype == "uint8", a.shape == {20, 19, 36, 16}, a.data holds the raw C-order bytes
//   RETURN_IF_ERROR(ilot::npy::WriteNpy("dist.npy", "float32", a.shape, dist.data()));
//
// Supported: dtypes uint8, bool, int32, float32, little-endian, C order, 0..6 dimensions.
// Anything else (another dtype, big-endian, fortran_order True, > 6 dims, a truncated file, a
// malformed header) is rejected with an InvalidArgument/DataLoss status naming the file.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace ilot::npy {

inline constexpr int kMaxNpyDims = 6;

struct NpyArray {
  std::string dtype;           ///< "uint8", "bool", "int32" or "float32"
  std::vector<int64_t> shape;  ///< C order (last axis fastest); empty = a scalar
  std::vector<uint8_t> data;   ///< Elements() * ItemSize(dtype) raw little-endian bytes

  [[nodiscard]] int64_t Elements() const;
};

/// Bytes per element of a supported dtype name, 0 for an unsupported one.
[[nodiscard]] int ItemSize(const std::string& dtype);

/// Parses a whole .npy file held in memory; `name` is only used in error messages.
absl::StatusOr<NpyArray> ParseNpy(const std::string& name, const std::string& bytes);

/// Reads a .npy file. NotFound if it cannot be opened.
absl::StatusOr<NpyArray> ReadNpy(const std::string& path);

/// Serialises to the .npy format (version 1.0, or 2.0 when the header needs it).
absl::StatusOr<std::string> SerializeNpy(const std::string& dtype,
                                         const std::vector<int64_t>& shape, const void* data);

/// Writes `data` (Elements * ItemSize bytes, C order) as a .npy file.
/// @returns InvalidArgument on an unsupported dtype or shape, Internal if writing fails.
absl::Status WriteNpy(const std::string& path, const std::string& dtype,
                      const std::vector<int64_t>& shape, const void* data);
absl::Status WriteNpy(const std::string& path, const NpyArray& array);

}  // namespace ilot::npy
