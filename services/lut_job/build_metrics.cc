#include "build_metrics.h"

namespace ilot::lutjob {

BuildMetrics::BuildMetrics(prometheus::Registry& registry)
    : family_(prometheus::BuildCounter()
                  .Name("ilot_lut_builds_total")
                  .Help("LUT builds ended, by result (done, failed, cancelled); cache hits and "
                        "joined requests are not builds")
                  .Register(registry)),
      done_(family_.Add({{"result", "done"}})),
      failed_(family_.Add({{"result", "failed"}})),
      cancelled_(family_.Add({{"result", "cancelled"}})) {}

void BuildMetrics::Count(BuildOutcome outcome) {
  switch (outcome) {
    case BuildOutcome::kDone:
      done_.Increment();
      return;
    case BuildOutcome::kFailed:
      failed_.Increment();
      return;
    case BuildOutcome::kCancelled:
      cancelled_.Increment();
      return;
  }
}

std::function<void(BuildOutcome)> BuildMetrics::Callback() {
  return [this](BuildOutcome outcome) { Count(outcome); };
}

}  // namespace ilot::lutjob
