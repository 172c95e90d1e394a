// Recording and replay of simulator (or real) sessions: the "ilot rawlog" binary format, one
// file holding the scenario it was recorded with and every sensors::SensorBundle in time order, so
// a replay rebuilds the same sensors and drives perception exactly like the live run.
//   auto w = RawlogWriter::Create("run.ilotlog", scenario);   // then (*w)->Write(bundle) ...
//   auto r = RawlogReader::Open("run.ilotlog");
//   while (auto b = (*r)->Next()) { if (!b.ok() || !*b) break; rig->Feed(**b); }
//
// Format (little-endian, version 1):
//   header:  "ILOTRAW1" | u32 version | u32 0 | str scenario_source | str scenario_yaml |
//            str robot_yaml | u64 xxh3-64 of the three strings' bytes      (str = u64 n, n bytes)
//   records: u32 'BNDL' (0x4c444e42) | u64 payload_bytes | u64 xxh3-64(payload) | payload
//   payload: i64 stamp_ns | u32 flags (bit 0: joint state) | [u32 n | f64 q[n]] | u32 frames |
//            frames, each  u32 kind (0 tof, 1 rgb, 2 lidar) | u32 sensor | i64 stamp_ns |
//              tof:   i32 width | i32 height | f32 depth_m[width*height]  (z-depth, 0 = none)
//              rgb:   i32 width | i32 height | u8 bgr[width*height*3]
//              lidar: f64 angle_min_rad | f64 angle_increment_rad | u32 n | f32 ranges_m[n]
// A file ends after its last complete record; a truncated or corrupt record is reported as
// DataLoss with its byte offset (the records before it remain readable).
#pragma once
#include <cstdint>
#include <fstream>
#include <memory>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "ilot/scenario/scenario.h"
#include "ilot/sensors/sensor_frame.h"

namespace ilot::scenario {

class RawlogWriter {
 public:
  static absl::StatusOr<std::unique_ptr<RawlogWriter>> Create(const std::string& path,
                                                              const Scenario& scenario);
  ~RawlogWriter();
  absl::Status Write(const sensors::SensorBundle& bundle);
  /// Flushes and closes; further writes fail.
  absl::Status Close();
  std::uint64_t bundles() const { return bundles_; }

 private:
  RawlogWriter() = default;
  std::string path_;
  std::ofstream out_;
  std::uint64_t bundles_ = 0;
};

class RawlogReader {
 public:
  /// NotFound if the file cannot be opened, DataLoss for a bad magic/version/header checksum.
  static absl::StatusOr<std::unique_ptr<RawlogReader>> Open(const std::string& path);
  /// The next bundle; nullopt at the clean end of the file.
  absl::StatusOr<std::optional<sensors::SensorBundle>> Next();
  /// The recorded scenario (its robot model from the recorded text, not from disk).
  absl::StatusOr<Scenario> LoadScenario() const;
  const std::string& scenario_source() const { return source_; }
  const std::string& scenario_yaml() const { return yaml_; }
  const std::string& robot_yaml() const { return robot_yaml_; }

 private:
  RawlogReader() = default;
  std::string path_;
  std::ifstream in_;
  std::string source_, yaml_, robot_yaml_;
};

}  // namespace ilot::scenario
