// ilot.v1.SensorInput (perception Ingest) -> sensor frame / joint state (services/perception,
// frame_convert.h) against the shipped scenarios: a Rejection or a frame that matches its
// sensor's spec, never a crash. The first byte picks the scenario.
#include <cmath>
#include <cstdlib>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include "frame_convert.h"
#include "fuzz_util.h"
#include "ilot/scenario/scenario.h"

namespace {

const std::vector<ilot::scenario::Scenario>& Scenarios() {
  static const auto* s = [] {
    auto* v = new std::vector<ilot::scenario::Scenario>;
    for (const char* n : {"cooking-island", "baxter-table", "scara-table"}) {
      auto sc = ilot::scenario::Scenario::Load(std::string(ILOT_SOURCE_DIR) + "/scenarios/" + n +
                                               ".yaml");
      if (!sc.ok()) std::abort();
      v->push_back(*std::move(sc));
    }
    return v;
  }();
  return *s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const auto& sc = Scenarios()[data[0] % Scenarios().size()];
  ilot::v1::SensorInput in;
  if (!in.ParseFromArray(data + 1, static_cast<int>(size - 1))) return 0;
  using ilot::perceptionsvc::Rejection;
  if (in.has_frame()) {
    auto f = ilot::perceptionsvc::FrameFromProto(in.frame(), sc);
    if (const auto* frame = std::get_if<ilot::sensors::SensorFrame>(&f)) {
      if (frame->sensor < 0 || frame->sensor >= static_cast<int>(sc.sensors.size())) std::abort();
      for (float d : frame->depth.depth_m)
        if (!std::isfinite(d) || d < 0) std::abort();
      for (float r : frame->scan.ranges_m)
        if (!std::isfinite(r) || r < 0) std::abort();
    }
  }
  if (in.has_joint_state()) {
    auto j = ilot::perceptionsvc::JointStateFromProto(in.joint_state(), sc);
    if (const auto* js = std::get_if<ilot::sensors::JointState>(&j)) {
      if (js->q.size() != sc.robot.joints().size()) std::abort();
      for (double q : js->q)
        if (!std::isfinite(q)) std::abort();
    }
  }
  return 0;
}
