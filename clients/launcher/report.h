// What `ilot up` measured during a run, the end-of-run report (text and JSON) and the plot (PNG,
// OpenCV): separation to the nearest person, speed override and risk (Fischer's K, the highest
// over the control points) over time, protective stops shaded.
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/status/status.h"

namespace ilot::launcher {

struct Sample {
  double t_s = 0;           ///< since the mission was submitted
  double separation_m = 0;  ///< +inf without people
  double override_ = 1;     ///< [0, 1]
  double risk_k = 0;        ///< max K over the control points
  bool stop = false;
};

struct Stop {
  double t_s = 0, duration_s = 0;
  std::string reason;
};

struct RunRecord {
  std::string scenario, lut, mission_state, mission_reason;
  double lut_seconds = 0;  ///< LUT build (or cache look-up) through lut-job
  bool lut_cached = false;
  int missions_submitted = 0, missions_done = 0, tasks_total = 0, tasks_done = 0;
  std::vector<double> cycle_times_s;
  std::vector<Sample> samples;
  std::vector<Stop> stops;
  std::vector<double> latency_ms;  ///< sensor source time -> controller receipt of a command
  std::vector<std::string> restarts, holds;
  double duration_s = 0;
  bool interrupted = false;

  /// Adds a telemetry sample; opens / closes stops on protective-stop edges.
  void Add(const Sample& s, const std::string& stop_reason);
  /// Closes a stop still open at the end.
  void Finish(double t_s);
};

struct Summary {
  double min_separation_m = 0;  ///< +inf: nobody was ever seen
  double reduced_speed_s = 0;   ///< override < 1 and no stop
  double stopped_s = 0;
  double p50_ms = 0, p95_ms = 0, p99_ms = 0, max_ms = 0;
};
Summary Summarise(const RunRecord& r);

/// The human-readable report.
std::string ReportText(const RunRecord& r, const Summary& s, const std::string& png_path);
/// The same as one JSON object.
std::string ReportJson(const RunRecord& r, const Summary& s, const std::string& png_path);
/// Three panels over time: separation (m), override, risk K; stops shaded red.
absl::Status WritePlot(const RunRecord& r, const std::string& path);

/// The q-quantile of `v` (nearest rank), 0 when empty.
double Quantile(std::vector<double> v, double q);

}  // namespace ilot::launcher
