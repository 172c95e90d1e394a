// lut-job's build counter, ilot_lut_builds_total{result="done|failed|cancelled"}: one increment per
// build that ended (JobManagerOptions::on_build_end), every series present from the start (a
// failure alert, deploy/prometheus/rules, sees 0 before the first failure, not an absent series).
#pragma once
#include <prometheus/counter.h>
#include <prometheus/registry.h>

#include "job_manager.h"

namespace ilot::lutjob {

class BuildMetrics {
 public:
  explicit BuildMetrics(prometheus::Registry& registry);
  void Count(BuildOutcome outcome);
  /// The manager's on_build_end reporting to this object (which must outlive the manager).
  std::function<void(BuildOutcome)> Callback();

 private:
  prometheus::Family<prometheus::Counter>& family_;
  prometheus::Counter& done_;
  prometheus::Counter& failed_;
  prometheus::Counter& cancelled_;
};

}  // namespace ilot::lutjob
