// Helpers of the mission tests: a fresh store file, valid missions without a scenario.
#pragma once
#include <unistd.h>

#include <filesystem>
#include <string>

#include "ilot/mission/mission.h"

namespace ilot::mission::testing {

/// A fresh empty directory for one test's database.
inline std::string FreshDir(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() /
                 ("ilot_mission_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d.string();
}

/// `n` tasks between two 3-joint poses, pick at (0.1 * i, 0, 0), place at (-0.1 * i, 0.5, 0).
inline ValidMission Tasks(int n, int priority = 0, std::string key = "") {
  ValidMission v;
  for (int i = 0; i < n; ++i) {
    ResolvedTask t;
    t.pick_station = "pick";
    t.pick_q = {0.1 * (i + 1), 0.0, 0.0};
    t.place_q = {-0.1 * (i + 1), 0.5, 0.0};
    v.tasks.push_back(t);
  }
  v.priority = priority;
  v.idempotency_key = std::move(key);
  v.submitted_by = "test";
  v.fingerprint = "n=" + std::to_string(n) + ";p=" + std::to_string(priority);
  return v;
}

}  // namespace ilot::mission::testing
