// Read-only memory mapping of a whole file (the LUT body is used in place, never copied).
//   auto m = ilot::util::MappedFile::Open("baxter.lut"); if (!m.ok()) ...; m->bytes()[0];
#pragma once
#include <cstdint>
#include <span>
#include <string>

#include "absl/status/statusor.h"

namespace ilot::util {

class MappedFile {
 public:
  /// Maps `path` read-only. NotFound / InvalidArgument (empty file) / Internal on mmap failure.
  static absl::StatusOr<MappedFile> Open(const std::string& path);
  MappedFile() = default;
  MappedFile(MappedFile&& other) noexcept;
  MappedFile& operator=(MappedFile&& other) noexcept;
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  ~MappedFile();

  [[nodiscard]] std::span<const uint8_t> bytes() const { return {data_, size_}; }
  [[nodiscard]] const std::string& path() const { return path_; }

 private:
  const uint8_t* data_ = nullptr;
  size_t size_ = 0;
  std::string path_;
};

}  // namespace ilot::util
