// Scene YAML (common/scene, Scene::Parse): a status or a scene whose ToYaml parses back (the
// header's round-trip promise); never a crash.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "ilot/scene/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto scene = ilot::scene::Scene::Parse(text, "fuzz.yaml");
  if (!scene.ok()) return 0;
  const std::string yaml = scene->ToYaml();
  auto again = ilot::scene::Scene::Parse(yaml, "roundtrip.yaml");
  if (!again.ok()) {
    std::fprintf(stderr, "scene does not round-trip:\n%s\n%s\n", yaml.c_str(),
                 std::string(again.status().message()).c_str());
    std::abort();
  }
  return 0;
}
