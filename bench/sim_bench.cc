// `ilot-bench sim [--quick] [--scenario NAME]`: the cell simulator's speed on every shipped
// scenario, one thread. Steps each scenario at 30 Hz (every sensor renders when due:
// cooking-island's ToF, RGB and LiDAR all run at 30 Hz, so each step renders all of them) and times
// Step(), which moves people, carts and the robot and ray-casts the due sensors. One JSON line per
// scenario:
//   scenario, sensors, sim_s, steps, frames, ms_per_step_p50/p90 (steps that rendered),
//   real_time_factor (wall / simulated time; < 1 keeps up), all_sensors_hz (steps per wall second
//   when every sensor is due each step). Target (issue 4): cooking-island all sensors at >= 30 Hz.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "ilot/scenario/cell_simulator.h"
#include "ilot/util/cli.h"
#include "ilot/util/large_buffers.h"

namespace {

using Clock = std::chrono::steady_clock;

int RunSimBench(const ilot::cli::Args& args) {
  ilot::util::KeepLargeBuffers();  // as ilot-sim runs it
  const bool quick = ilot::cli::HasFlag(args, "--quick");
  const double sim_s = quick ? 1.0 : 4.0, dt = 1.0 / 30.0;
  const std::optional<std::string> only = ilot::cli::Flag(args, "--scenario");
  for (const char* name : {"scara-table", "baxter-table", "cooking-island"}) {
    if (only && *only != name) continue;
    auto scenario = ilot::scenario::Scenario::Load(std::string("scenarios/") + name + ".yaml");
    if (!scenario.ok()) {
      std::fprintf(stderr, "sim bench: %s\n", scenario.status().ToString().c_str());
      return 1;
    }
    auto sim = ilot::scenario::CellSimulator::Create(*scenario);
    if (!sim.ok()) {
      std::fprintf(stderr, "sim bench: %s\n", sim.status().ToString().c_str());
      return 1;
    }
    int tof = 0, rgb = 0, lidar = 0;
    double max_rate = 0.0;
    for (const auto& s : scenario->sensors) {
      tof += s.kind == ilot::sensors::SensorKind::kTof;
      rgb += s.kind == ilot::sensors::SensorKind::kRgb;
      lidar += s.kind == ilot::sensors::SensorKind::kLidar;
      max_rate = std::max(max_rate, s.rate_hz);
    }
    std::vector<double> ms;
    std::size_t frames = 0;
    double min_rate = 1e9;
    for (const auto& s : scenario->sensors) min_rate = std::min(min_rate, s.rate_hz);
    const int steps = static_cast<int>(sim_s / dt + 0.5);
    const auto t_all = Clock::now();
    for (int k = 0; k < steps; ++k) {
      const auto t0 = Clock::now();
      const auto bundles = (*sim)->Step(dt);
      const double step_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      std::size_t n = 0;
      for (const auto& b : bundles) n += b.frames.size();
      if (n > 0) ms.push_back(step_ms);  // steps that rendered something
      frames += n;
    }
    const double wall_s = std::chrono::duration<double>(Clock::now() - t_all).count();
    std::sort(ms.begin(), ms.end());
    const bool all_due_each_step = min_rate >= 30.0 - 1e-9;
    std::printf(
        "{\"bench\":\"sim\",\"scenario\":\"%s\",\"sensors\":{\"tof\":%d,\"rgb\":%d,\"lidar\":%d},"
        "\"max_rate_hz\":%.0f,\"sim_s\":%.2f,\"steps\":%d,\"frames\":%zu,\"ms_per_step_p50\":%.2f,"
        "\"ms_per_step_p90\":%.2f,\"real_time_factor\":%.3f,\"all_sensors_hz\":%s}\n",
        name, tof, rgb, lidar, max_rate, sim_s, steps, frames, ms[ms.size() / 2],
        ms[ms.size() * 9 / 10], wall_s / sim_s,
        all_due_each_step ? std::to_string(1e3 / ms[ms.size() / 2]).substr(0, 6).c_str() : "null");
    std::fflush(stdout);
  }
  return 0;
}

const ilot::cli::Registrar kReg{"sim", "cell simulator speed per shipped scenario (one thread)",
                                &RunSimBench};

}  // namespace
