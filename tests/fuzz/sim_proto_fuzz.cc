// ilot.v1.JointTrajectory (ilot-sim SetTrajectory) -> scenario::JointTrajectory
// (services/sim/sim_convert.h), then the simulator's own check (CellSimulator::SetTrajectory)
// a status, or a trajectory the simulator takes; never a crash.
#include <cstdlib>
#include <memory>
#include <string>

#include "ilot/scenario/cell_simulator.h"
#include "sim_convert.h"

namespace {

ilot::scenario::CellSimulator& Sim() {
  static ilot::scenario::CellSimulator* sim = [] {
    auto sc = ilot::scenario::Scenario::Load(std::string(ILOT_SOURCE_DIR) +
                                             "/scenarios/cooking-island.yaml");
    if (!sc.ok()) std::abort();
    auto s = ilot::scenario::CellSimulator::Create(*sc);
    if (!s.ok()) std::abort();
    return s->release();
  }();
  return *sim;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  ilot::v1::JointTrajectory p;
  if (!p.ParseFromArray(data, static_cast<int>(size))) return 0;
  auto t = ilot::simsvc::FromProto(p);
  if (!t.ok()) return 0;
  (void)Sim().SetTrajectory(*std::move(t));
  return 0;
}
