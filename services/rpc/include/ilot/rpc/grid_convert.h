// Conversions between the workspace grid of common/grid and its proto (ilot.v1.WorkspaceGrid),
// shared by every service and client that sends or receives grids.
#pragma once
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

}  // namespace ilot::rpc
