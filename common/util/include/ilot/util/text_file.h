// Reading a whole text file (YAML, JSON side files, scenarios) with an error that names the path.
//   absl::StatusOr<std::string> text = ilot::util::ReadTextFile("robots/baxter.yaml");
#pragma once
#include <string>

#include "absl/status/statusor.h"

namespace ilot::util {

/// The file's bytes. NotFound "<path>: no such file" when it does not exist, InvalidArgument
/// "<path>: is a directory, not a file" for a directory, PermissionDenied / Internal for files
/// that exist but cannot be read.
absl::StatusOr<std::string> ReadTextFile(const std::string& path);

}  // namespace ilot::util
