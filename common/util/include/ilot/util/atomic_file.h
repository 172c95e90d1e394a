// Crash-safe file writing: bytes go to "<path>.tmp.<pid>", are fsync'ed, then renamed over
// <path>. A crash leaves at most a *.tmp.* file, never a partial file under the final name.
//   ilot::util::AtomicFileWriter w(path); w.Write(buf, n); absl::Status s = w.Commit();
#pragma once
#include <cstdio>
#include <string>

#include "absl/status/status.h"

namespace ilot::util {

class AtomicFileWriter {
 public:
  explicit AtomicFileWriter(std::string path);
  ~AtomicFileWriter();  ///< Removes the temporary file unless Commit() succeeded.
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  absl::Status status() const { return status_; }
  void Write(const void* data, size_t size);
  /// Overwrites bytes at `offset` (already written) — used to patch headers.
  void WriteAt(uint64_t offset, const void* data, size_t size);
  uint64_t size() const { return size_; }
  absl::Status Commit();

 private:
  std::string path_;
  std::string tmp_path_;
  std::FILE* f_ = nullptr;
  uint64_t size_ = 0;
  bool committed_ = false;
  absl::Status status_;
};

/// Removes leftover "*.tmp.*" files in `dir` (from crashed writers). Returns how many.
int RemoveStaleTempFiles(const std::string& dir);

}  // namespace ilot::util
