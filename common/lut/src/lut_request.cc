#include "ilot/lut/lut_request.h"

#include <cstdlib>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"

namespace ilot::lut {

absl::StatusOr<std::pair<int, int>> ParseShard(const std::string& spec) {
  const std::vector<std::string> f = absl::StrSplit(spec, '/');
  std::string first = f.empty() ? "" : f[0];
  if (first == "env") {
    const char* e = std::getenv("JOB_COMPLETION_INDEX");
    if (e == nullptr)
      return absl::InvalidArgumentError("--shard env/N: JOB_COMPLETION_INDEX is not set");
    first = e;
  }
  const auto bad = [&] {
    return absl::InvalidArgumentError(
        absl::StrCat("--shard '", spec, "': expected i/N with 0 <= i < N"));
  };
  if (f.size() != 2) return bad();
  const absl::StatusOr<int64_t> n = cli::ParseInt(f[1], "--shard", 1, 1 << 20);
  if (!n.ok()) return bad();
  const absl::StatusOr<int64_t> i = cli::ParseInt(first, "--shard", 0, *n - 1);
  if (!i.ok()) return bad();
  return std::pair{static_cast<int>(*i), static_cast<int>(*n)};
}

absl::StatusOr<LutInputs> ResolveInputs(const std::string& robot_path,
                                        const std::vector<std::string>& part_paths,
                                        const std::string& bodies, const std::string& grid_spec) {
  auto robot = robot::RobotModel::Load(robot_path);
  if (!robot.ok()) return robot.status();
  for (const auto& p : part_paths) {
    auto part = robot::Part::Load(p);
    if (!part.ok()) return part.status();
    if (auto st = robot->Attach(*part); !st.ok()) return st;
  }
  LutInputs in{*std::move(robot), {}, {}};
  if (bodies == "all" || bodies.empty()) {
    in.bodies = {true, true};
  } else if (bodies == "robot") {
    in.bodies = {true, false};
  } else if (bodies == "parts") {
    in.bodies = {false, true};
    if (part_paths.empty())
      return absl::InvalidArgumentError("--bodies parts needs at least one --tool");
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat("--bodies '", bodies, "': expected all, robot or parts"));
  }
  if (!grid_spec.empty()) {
    auto g = grid::ParseGrid(grid_spec);
    if (!g.ok()) return g.status();
    in.grid = *g;
  } else if (in.robot.reference_grid()) {
    in.grid = *in.robot.reference_grid();
  } else {
    return absl::InvalidArgumentError(absl::StrCat(robot_path, ": no reference_grid; pass --grid"));
  }
  return in;
}

absl::StatusOr<LutInputs> InputsFromArgs(const cli::Args& args) {
  const auto robot = cli::Flag(args, "--robot");
  if (!robot) return absl::InvalidArgumentError("--robot FILE is required");
  std::vector<std::string> parts;
  for (size_t i = 0; i + 1 < args.size(); ++i) {
    if (args[i] == "--tool") parts.push_back(args[i + 1]);
  }
  return ResolveInputs(*robot, parts, cli::FlagOr(args, "--bodies", "all"),
                       cli::FlagOr(args, "--grid", ""));
}

}  // namespace ilot::lut
