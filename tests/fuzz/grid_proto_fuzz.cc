// ilot.v1.WorkspaceGrid -> grid::WorkspaceGrid (services/rpc/grid_convert.h), then the check
// every service applies to a grid from the wire (grid::Validate): a validated grid must have a
// cell count that fits its limits and round-trips through the proto.
#include <cstdlib>

#include "ilot/grid/workspace_grid.h"
#include "ilot/rpc/grid_convert.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  ilot::v1::WorkspaceGrid p;
  if (!p.ParseFromArray(data, static_cast<int>(size))) return 0;
  const ilot::grid::WorkspaceGrid g = ilot::rpc::FromProto(p);
  if (!ilot::grid::Validate(g).ok()) return 0;
  if (g.Cells() < 1 || g.Cells() > ilot::grid::kMaxCells) std::abort();
  ilot::v1::WorkspaceGrid back;
  ilot::rpc::ToProto(g, &back);
  if (!(ilot::rpc::FromProto(back) == g)) std::abort();
  return 0;
}
