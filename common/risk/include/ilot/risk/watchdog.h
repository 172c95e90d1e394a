// Deadlines on the safety monitor's inputs: each input (a sensor, grid updates, C-space updates,
// trajectories, joint states) has a deadline; an input whose newest data is older than it (or
// that never arrived) is stale. Data ages are measured on one clock: `now` and the data's source
// time in the same time base (unix ns in the services, simulated ns in tests and the soak).
//   Watchdogs w;  int cam = *w.Add("sensor:tof_left", 200'000'000);
//   w.Feed(cam, frame_source_ns, now_ns);  ...  std::optional<int> s = w.FirstStale(now_ns);
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace ilot::risk {

class Watchdogs {
 public:
  /// Data stamped later than now + this is rejected (a clock or a sender that is wrong; it
  /// would keep the input fresh for ever).
  static constexpr int64_t kMaxFutureNs = 1'000'000'000;

  /// @returns the input's index; InvalidArgument for an empty or duplicate name or a
  /// deadline <= 0.
  absl::StatusOr<int> Add(std::string name, int64_t deadline_ns);
  /// Records data of input `i` with source time `source_ns`. InvalidArgument (nothing recorded)
  /// for a bad index or a time more than kMaxFutureNs ahead of `now_ns`. Older data than the
  /// newest recorded is accepted and does not make the input older.
  absl::Status Feed(int i, int64_t source_ns, int64_t now_ns);
  /// Age of input i's newest data at now (INT64_MAX when none arrived).
  [[nodiscard]] int64_t Age(int i, int64_t now_ns) const;
  [[nodiscard]] bool Stale(int i, int64_t now_ns) const;
  /// The first stale input in the order they were added, nullopt if none; input `skip` is not
  /// considered. Add inputs upstream first (sensors before the grid built from them), so a
  /// silent sensor is named rather than what it starves.
  [[nodiscard]] std::optional<int> FirstStale(int64_t now_ns, int skip = -1) const;
  [[nodiscard]] int size() const { return static_cast<int>(inputs_.size()); }
  [[nodiscard]] const std::string& name(int i) const {
    return inputs_[static_cast<size_t>(i)].name;
  }
  [[nodiscard]] int64_t deadline_ns(int i) const {
    return inputs_[static_cast<size_t>(i)].deadline_ns;
  }
  /// Index of the input named `name`, -1 if none.
  [[nodiscard]] int Find(std::string_view name) const;

 private:
  struct Input {
    std::string name;
    int64_t deadline_ns = 0;
    std::optional<int64_t> newest_ns;
  };
  std::vector<Input> inputs_;
};

}  // namespace ilot::risk
