// The LUT a benchmark runs a scenario's robot on: out/luts/<robot>.lut when the scenario uses the
// robot's reference grid, else out/luts/<robot>-<scenario>.lut; opened and checked against its
// content hash, built (2 threads, progress line on stderr) when missing or stale.
//   auto src = bench::OpenOrBuildScenarioLut(scenario, "safety bench");
#pragma once
#include <cstdio>
#include <filesystem>
#include <string>

#include "absl/status/statusor.h"
#include "ilot/cspace/run_source.h"
#include "ilot/lut/lut_file.h"
#include "ilot/scenario/scenario.h"

namespace bench {

inline absl::StatusOr<ilot::cspace::RunSource> OpenOrBuildScenarioLut(
    const ilot::scenario::Scenario& sc, const char* who) {
  const auto& robot = sc.robot;
  const bool reference = robot.reference_grid() && *robot.reference_grid() == sc.grid;
  const std::string path = reference ? "out/luts/" + robot.name() + ".lut"
                                     : "out/luts/" + robot.name() + "-" + sc.name + ".lut";
  const auto hash = ilot::lut::ContentHash(robot, sc.grid, {});
  auto src = ilot::cspace::RunSource::Open(path, hash);
  if (src.ok()) return src;
  std::fprintf(stderr, "%s: building %s\n", who, path.c_str());
  std::error_code ec;
  std::filesystem::create_directories("out/luts", ec);
  ilot::lut::BuildOptions o;
  o.grid = sc.grid;
  o.threads = 2;
  if (auto st = ilot::lut::BuildLut(robot, o, path); !st.ok()) return st.status();
  return ilot::cspace::RunSource::Open(path, hash);
}

}  // namespace bench
