// Scenario YAML (common/scenario, Scenario::Parse): a status or a scenario, never a crash. The
// robot file a scenario names is given as text (the shipped robot whose name the input contains,
// else the UR5e), as a replay does, so that the fuzzer never reads files it names.
#include <string>
#include <utility>
#include <vector>

#include "fuzz_util.h"
#include "ilot/scenario/scenario.h"

namespace {

const std::vector<std::pair<std::string, std::string>>& Robots() {
  static const auto* robots = [] {
    auto* r = new std::vector<std::pair<std::string, std::string>>;
    for (const char* name : {"baxter-right", "abb-irb910sc-2d", "abb-irb910sc-3d", "ur5e"})
      r->emplace_back(name, ilot::fuzz::SourceFile(std::string("robots/") + name + ".yaml"));
    return r;
  }();
  return *robots;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string* robot = &Robots().back().second;
  for (const auto& [name, yaml] : Robots()) {
    if (text.find(name) != std::string::npos) {
      robot = &yaml;
      break;
    }
  }
  auto sc = ilot::scenario::Scenario::Parse(text, "scenarios/fuzz.yaml", *robot);
  if (!sc.ok()) return 0;
  (void)sc->StaticScene();
  (void)sc->RobotShapesW(sc->q_initial);
  return 0;
}
