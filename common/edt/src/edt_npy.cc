#include "ilot/edt/edt_npy.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "ilot/npy/npy.h"
#include "ilot/util/cli.h"

namespace ilot::edt {

absl::StatusOr<std::vector<float>> ParseWeights(const std::string& csv) {
  std::vector<float> out;
  if (csv.empty()) return out;
  for (absl::string_view part : absl::StrSplit(csv, ',')) {
    const absl::StatusOr<double> v =
        cli::ParseDouble(std::string(absl::StripAsciiWhitespace(part)), "--weights");
    const float w = v.ok() ? static_cast<float>(*v) : 0.0F;
    if (!(w > 0.0F) || !std::isfinite(w)) {
      return absl::InvalidArgumentError(
          absl::StrCat("--weights: '", part, "' is not a positive number (in '", csv, "')"));
    }
    out.push_back(w);
  }
  return out;
}

absl::StatusOr<std::vector<bool>> ParsePeriodic(const std::string& csv) {
  std::vector<bool> out;
  if (csv.empty()) return out;
  for (absl::string_view part : absl::StrSplit(csv, ',')) {
    const std::string p = absl::AsciiStrToLower(absl::StripAsciiWhitespace(part));
    if (p == "1" || p == "true") {
      out.push_back(true);
    } else if (p == "0" || p == "false") {
      out.push_back(false);
    } else {
      return absl::InvalidArgumentError(
          absl::StrCat("--periodic: '", part, "' is not 0 or 1 (in '", csv, "')"));
    }
  }
  return out;
}

absl::Status DistanceNpyFile(const NpyDistanceRequest& request) {
  auto weights = ParseWeights(request.weights);
  if (!weights.ok()) return weights.status();
  auto periodic = ParsePeriodic(request.periodic);
  if (!periodic.ok()) return periodic.status();
  auto grid = npy::ReadNpy(request.in);
  if (!grid.ok()) return grid.status();
  if (grid->dtype != "uint8" && grid->dtype != "bool") {
    return absl::InvalidArgumentError(absl::StrCat(request.in, ": dtype ", grid->dtype,
                                                   " not supported, expected uint8 or bool"));
  }
  const int rank = static_cast<int>(grid->shape.size());
  if (rank < 1 || rank > kMaxDims) {
    return absl::InvalidArgumentError(
        absl::StrCat(request.in, ": ", rank, " dimensions, expected 1..", kMaxDims));
  }
  GridShape shape;
  for (const int64_t d : grid->shape) {
    if (d < 1 || d > std::numeric_limits<int32_t>::max()) {
      return absl::InvalidArgumentError(absl::StrCat(
          request.in, ": shape (", absl::StrJoin(grid->shape, ", "), ") has an empty axis"));
    }
    shape.dims.push_back(static_cast<int>(d));
  }
  if (!weights->empty() && static_cast<int>(weights->size()) != rank) {
    return absl::InvalidArgumentError(
        absl::StrCat("--weights has ", weights->size(), " values, the grid has ", rank, " axes"));
  }
  if (!periodic->empty() && static_cast<int>(periodic->size()) != rank) {
    return absl::InvalidArgumentError(
        absl::StrCat("--periodic has ", periodic->size(), " values, the grid has ", rank, " axes"));
  }
  shape.weights = *weights;
  shape.periodic = *periodic;
  if (auto st = ValidateShape(shape); !st.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(request.in, ": ", st.message()));
  }
  if (std::none_of(grid->data.begin(), grid->data.end(), [](uint8_t v) { return v != 0; })) {
    return absl::InvalidArgumentError(
        absl::StrCat(request.in, ": no obstacle cell (nonzero), the distance is undefined"));
  }
  std::vector<float> dist(grid->data.size());
  if (auto st = Distance(shape, grid->data, dist, {}, request.options); !st.ok()) return st;
  return npy::WriteNpy(request.out, "float32", grid->shape, dist.data());
}

}  // namespace ilot::edt
