// Helpers shared by the libFuzzer targets of tests/fuzz (README.md there).
#pragma once
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "ilot/util/text_file.h"

namespace ilot::fuzz {

/// A file of the source tree (ILOT_SOURCE_DIR is set by tests/fuzz/CMakeLists.txt); aborts if it
/// cannot be read, so that a missing seed input is a loud failure, not a silently weaker fuzzer.
inline std::string SourceFile(const std::string& relative) {
  const std::string path = std::string(ILOT_SOURCE_DIR) + "/" + relative;
  auto text = util::ReadTextFile(path);
  if (!text.ok()) {
    std::fprintf(stderr, "fuzz: cannot read %s: %s\n", path.c_str(),
                 std::string(text.status().message()).c_str());
    std::abort();
  }
  return *std::move(text);
}

/// One scratch file per fuzzer process for readers that take a path (mmap, ifstream): the
/// input's bytes replace its content on every call.
class ScratchFile {
 public:
  explicit ScratchFile(const std::string& suffix)
      : path_("/tmp/ilot_fuzz_" + std::to_string(::getpid()) + suffix) {}
  ~ScratchFile() { std::remove(path_.c_str()); }
  const std::string& Write(const uint8_t* data, size_t size) {
    std::ofstream out(path_, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    out.close();
    if (!out) std::abort();
    return path_;
  }

 private:
  std::string path_;
};

}  // namespace ilot::fuzz
