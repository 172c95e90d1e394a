#include "ilot/grid/workspace_grid.h"

#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "ilot/util/cli.h"

namespace ilot::grid {

absl::Status Validate(const WorkspaceGrid& g) {
  if (!g.origin_0.allFinite()) return absl::InvalidArgumentError("grid origin must be finite");
  if (g.origin_0.cwiseAbs().maxCoeff() > kMaxOriginM) {
    return absl::InvalidArgumentError(absl::StrCat("grid origin must lie within +-", kMaxOriginM,
                                                   " m of the base, got [", g.origin_0.x(), ", ",
                                                   g.origin_0.y(), ", ", g.origin_0.z(), "]"));
  }
  if (!(g.cell_m > 0) || !std::isfinite(g.cell_m)) {
    return absl::InvalidArgumentError(absl::StrCat("grid cell must be > 0, got ", g.cell_m));
  }
  if (g.cell_m < kMinCellM || g.cell_m > kMaxCellM) {
    return absl::InvalidArgumentError(
        absl::StrCat("grid cell ", g.cell_m, " m is outside [", kMinCellM, ", ", kMaxCellM, "] m"));
  }
  for (int d : g.dims) {
    if (d < 1 || d > kMaxCellsPerAxis) {
      return absl::InvalidArgumentError(
          absl::StrCat("grid dims must be integers in 1..", kMaxCellsPerAxis, ", got ", d));
    }
  }
  if (g.Cells() > kMaxCells) {
    return absl::InvalidArgumentError(absl::StrCat("grid has more than ", kMaxCells, " cells"));
  }
  return absl::OkStatus();
}

absl::StatusOr<WorkspaceGrid> ParseGrid(const std::string& spec) {
  const std::vector<std::string> f = absl::StrSplit(spec, ',');
  if (f.size() != 7) {
    return absl::InvalidArgumentError(
        absl::StrCat("--grid '", spec, "': expected ox,oy,oz,cell,nx,ny,nz (metres, cells)"));
  }
  WorkspaceGrid g;
  double v[4];
  for (size_t i = 0; i < 4; ++i) {
    absl::StatusOr<double> x = cli::ParseDouble(f[i], "--grid");
    if (!x.ok()) return x.status();
    v[i] = *x;
  }
  g.origin_0 = {v[0], v[1], v[2]};
  g.cell_m = v[3];
  for (size_t i = 0; i < 3; ++i) {
    absl::StatusOr<int64_t> n = cli::ParseInt(f[4 + i], "--grid", 1, kMaxCellsPerAxis);
    if (!n.ok()) return n.status();
    g.dims[i] = static_cast<int>(*n);
  }
  if (absl::Status st = Validate(g); !st.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("--grid: ", st.message()));
  }
  return g;
}

std::string FormatGrid(const WorkspaceGrid& g) {
  return absl::StrFormat("%.17g,%.17g,%.17g,%.17g,%d,%d,%d", g.origin_0.x(), g.origin_0.y(),
                         g.origin_0.z(), g.cell_m, g.dims[0], g.dims[1], g.dims[2]);
}

}  // namespace ilot::grid
