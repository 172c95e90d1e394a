// Conversions between the workspace grid of common/grid and its proto (ilot.v1.WorkspaceGrid),
// shared by every service and client that sends or receives grids.
#pragma once
#include <cmath>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "ilot/grid/workspace_grid.h"
#include "ilot/v1/common.pb.h"

namespace ilot::rpc {

inline void ToProto(const grid::WorkspaceGrid& g, v1::WorkspaceGrid* p) {
  p->mutable_origin_m()->set_x(g.origin_0.x());
  p->mutable_origin_m()->set_y(g.origin_0.y());
  p->mutable_origin_m()->set_z(g.origin_0.z());
  p->set_cell_m(g.cell_m);
  p->set_nx(static_cast<uint32_t>(g.dims[0]));
  p->set_ny(static_cast<uint32_t>(g.dims[1]));
  p->set_nz(static_cast<uint32_t>(g.dims[2]));
}

inline grid::WorkspaceGrid FromProto(const v1::WorkspaceGrid& p) {
  return {{p.origin_m().x(), p.origin_m().y(), p.origin_m().z()},
          p.cell_m(),
          {static_cast<int>(p.nx()), static_cast<int>(p.ny()), static_cast<int>(p.nz())}};
}

/// A received grid as a workspace grid, each field checked (finite, within the grid limits of
/// ilot/grid/workspace_grid.h, grid::Validate) before any conversion, so that an error names
/// the field ("grid.cell_m: ...").
inline absl::StatusOr<grid::WorkspaceGrid> CheckedFromProto(const v1::WorkspaceGrid& p) {
  const double origin[3] = {p.origin_m().x(), p.origin_m().y(), p.origin_m().z()};
  const char* names[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(origin[a]) || std::abs(origin[a]) > grid::kMaxOriginM) {
      return absl::InvalidArgumentError(absl::StrCat("grid.origin_m.", names[a], ": ", origin[a],
                                                     " is not a finite value within +-",
                                                     grid::kMaxOriginM, " m"));
    }
  }
  if (!std::isfinite(p.cell_m()) || p.cell_m() < grid::kMinCellM || p.cell_m() > grid::kMaxCellM) {
    return absl::InvalidArgumentError(absl::StrCat("grid.cell_m: ", p.cell_m(), " is outside [",
                                                   grid::kMinCellM, ", ", grid::kMaxCellM, "] m"));
  }
  const uint32_t dims[3] = {p.nx(), p.ny(), p.nz()};
  const char* dim_names[3] = {"nx", "ny", "nz"};
  for (int a = 0; a < 3; ++a) {
    if (dims[a] < 1 || dims[a] > static_cast<uint32_t>(grid::kMaxCellsPerAxis)) {
      return absl::InvalidArgumentError(absl::StrCat("grid.", dim_names[a], ": ", dims[a],
                                                     " is outside 1..", grid::kMaxCellsPerAxis));
    }
  }
  grid::WorkspaceGrid g = FromProto(p);
  if (absl::Status st = grid::Validate(g); !st.ok()) return st;
  return g;
}

}  // namespace ilot::rpc
