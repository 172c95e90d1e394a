// The largest request message each ilot server accepts, one table (ServerOptions::FromArgs takes
// a service's entry; `--max-receive-bytes N` overrides it). Each limit is the service's largest
// real request, measured by services/rpc/test/limits_test.cc from the shipped scenarios and
// robots, times a margin of 1.5, rounded up to a power of two, at least 64 KiB. A message over
// the limit is refused by gRPC with RESOURCE_EXHAUSTED before it reaches a handler.
#pragma once
#include <array>
#include <string_view>

namespace ilot::rpc::limits {

inline constexpr int kKiB = 1024;
inline constexpr int kMiB = 1024 * 1024;
/// The margin a limit keeps over the largest real message, and the floor.
inline constexpr double kMargin = 1.5;
inline constexpr int kFloorBytes = 64 * kKiB;
/// For a service not in the table (gRPC's own default is 4 MiB too).
inline constexpr int kDefaultBytes = 4 * kMiB;
/// The longest trajectory the limits are sized for (waypoints of a full joint vector).
inline constexpr int kMaxTrajectoryWaypoints = 5000;

struct MessageLimit {
  std::string_view service;  ///< as in ports.h
  int max_request_bytes;
  std::string_view largest;  ///< the largest real request it is sized to
};

inline constexpr std::array kRequestLimits{
    MessageLimit{"lut-job", kFloorBytes,
                 "SubmitBuild: the largest shipped robot YAML (baxter-right, 3.2 KB) and the tools "
                 "(3.7 KB)"},
    MessageLimit{"cspace", 4 * kMiB,
                 "Project: a GridDelta snapshot listing every cell of the largest shipped "
                 "grid (cooking-island, 100x100x50: 2.0 MB)"},
    MessageLimit{"planning", kFloorBytes, "SetGoal / SetRobotState: one joint vector (< 1 KB)"},
    MessageLimit{"ilot-sim", 1 * kMiB,
                 "SetTrajectory: 5000 waypoints of 7 joints with velocities (0.6 MB)"},
    MessageLimit{"perception", 2 * kMiB, "Ingest: a 640x480 ToF depth frame, float32 (1.23 MB)"},
    MessageLimit{"safety-monitor", kFloorBytes, "Reset / GetState: empty requests"},
    MessageLimit{"mission", kFloorBytes,
                 "Submit: 100 tasks with joint targets, longest key and description (13 KB)"},
};

/// The largest request `service` accepts (kDefaultBytes for a service not in the table).
constexpr int MaxRequestBytes(std::string_view service) {
  for (const MessageLimit& l : kRequestLimits) {
    if (l.service == service) return l.max_request_bytes;
  }
  return kDefaultBytes;
}

/// The limit for a largest real message of `bytes`: kMargin times it, rounded up to a power
/// of two, at least kFloorBytes.
constexpr int SizedTo(long long bytes) {
  const double want = static_cast<double>(bytes) * kMargin;
  long long limit = kFloorBytes;
  while (static_cast<double>(limit) < want) limit *= 2;
  return static_cast<int>(limit);
}

}  // namespace ilot::rpc::limits
