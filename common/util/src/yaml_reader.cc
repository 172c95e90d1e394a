#include "ilot/util/yaml_reader.h"

namespace ilot::util {

absl::StatusOr<YAML::Node> ParseYamlMap(const std::string& text, const std::string& source) {
  try {
    YAML::Node root = YAML::Load(text);
    if (!root.IsMap()) return absl::InvalidArgumentError(source + ": expected a YAML map");
    return root;
  } catch (const YAML::Exception& e) {
    return absl::InvalidArgumentError(absl::StrFormat("%s:%d:%d: YAML syntax error: %s", source,
                                                      e.mark.line + 1, e.mark.column + 1, e.msg));
  }
}

}  // namespace ilot::util
