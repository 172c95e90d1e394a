#include "ilot/cspace/cspace_runs.h"

#include <algorithm>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"

namespace ilot::cspace {

absl::StatusOr<std::vector<uint32_t>> EncodeRuns(std::span<const uint8_t> grid) {
  if (grid.size() > std::numeric_limits<uint32_t>::max()) {
    return absl::InvalidArgumentError(
        absl::StrCat("C-space grid of ", grid.size(), " cells: runs address at most 2^32 - 1"));
  }
  std::vector<uint32_t> runs;
  const auto n = static_cast<uint32_t>(grid.size());
  for (uint32_t i = 0; i < n;) {
    if (grid[i] == 0) {
      ++i;
      continue;
    }
    uint32_t j = i;
    while (j < n && grid[j] != 0) ++j;
    runs.push_back(i);
    runs.push_back(j - i);
    i = j;
  }
  return runs;
}

absl::Status DecodeRuns(std::span<const uint32_t> runs, std::span<uint8_t> grid) {
  if (runs.size() % 2 != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("runs: ", runs.size(), " values, not (start, length) pairs"));
  }
  uint64_t end = 0;  // end of the previous run
  for (size_t i = 0; i < runs.size(); i += 2) {
    const uint64_t start = runs[i], length = runs[i + 1];
    auto bad = [&](absl::string_view why) {
      return absl::InvalidArgumentError(
          absl::StrCat("run ", i / 2, " (start ", start, ", length ", length, ") ", why));
    };
    if (length == 0) return bad("is empty");
    if (start < end) return bad(absl::StrCat("starts before the previous run ends (", end, ")"));
    if (start + length > grid.size())
      return bad(absl::StrCat("ends past the grid's ", grid.size(), " cells"));
    end = start + length;
  }
  std::fill(grid.begin(), grid.end(), uint8_t{0});
  for (size_t i = 0; i < runs.size(); i += 2) {
    const auto first = grid.begin() + static_cast<std::ptrdiff_t>(runs[i]);
    std::fill(first, first + static_cast<std::ptrdiff_t>(runs[i + 1]), uint8_t{1});
  }
  return absl::OkStatus();
}

}  // namespace ilot::cspace
