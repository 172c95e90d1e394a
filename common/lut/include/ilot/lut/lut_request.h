// What a LUT is built from, as given on a command line: a robot file, attached part files, the
// body selection and the workspace grid. Shared by `ilotctl lut build`, the lut-job workers and
// the benchmarks, so that all of them resolve the same inputs to the same content hash.
//   --robot FILE [--tool FILE]... [--bodies all|robot|parts] [--grid ox,oy,oz,cell,nx,ny,nz]
#pragma once
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "ilot/grid/workspace_grid.h"
#include "ilot/lut/cell_projector.h"
#include "ilot/robot/robot_model.h"
#include "ilot/util/cli.h"

namespace ilot::lut {

struct LutInputs {
  robot::RobotModel robot;
  grid::WorkspaceGrid grid;
  BodySelection bodies;
};

/// Loads the robot and parts and resolves the grid (the robot's reference_grid by default).
absl::StatusOr<LutInputs> ResolveInputs(const std::string& robot_path,
                                        const std::vector<std::string>& part_paths,
                                        const std::string& bodies, const std::string& grid_spec);
/// Same, from --robot, --tool (repeatable), --bodies, --grid flags.
absl::StatusOr<LutInputs> InputsFromArgs(const cli::Args& args);

/// Parses "i/N" (i may be the word "env": $JOB_COMPLETION_INDEX, as in a Kubernetes Indexed Job).
absl::StatusOr<std::pair<int, int>> ParseShard(const std::string& spec);

}  // namespace ilot::lut
