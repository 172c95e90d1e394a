#include "ilot/util/atomic_file.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "absl/strings/str_cat.h"

namespace ilot::util {

AtomicFileWriter::AtomicFileWriter(std::string path)
    : path_(std::move(path)), tmp_path_(absl::StrCat(path_, ".tmp.", ::getpid())) {
  f_ = std::fopen(tmp_path_.c_str(), "wb");
  if (f_ == nullptr) {
    status_ = absl::PermissionDeniedError(
        absl::StrCat(tmp_path_, ": cannot create: ", std::strerror(errno)));
  }
}

AtomicFileWriter::~AtomicFileWriter() {
  if (f_ != nullptr) std::fclose(f_);
  if (!committed_) std::remove(tmp_path_.c_str());
}

void AtomicFileWriter::Write(const void* data, size_t size) {
  if (!status_.ok() || size == 0) return;
  if (std::fwrite(data, 1, size, f_) != size) {
    status_ = absl::ResourceExhaustedError(
        absl::StrCat(tmp_path_, ": write failed: ", std::strerror(errno)));
  }
  size_ += size;
}

void AtomicFileWriter::WriteAt(uint64_t offset, const void* data, size_t size) {
  if (!status_.ok()) return;
  if (std::fseek(f_, static_cast<long>(offset), SEEK_SET) != 0 ||
      std::fwrite(data, 1, size, f_) != size || std::fseek(f_, 0, SEEK_END) != 0) {
    status_ = absl::InternalError(absl::StrCat(tmp_path_, ": patch write failed"));
  }
}

absl::Status AtomicFileWriter::Commit() {
  if (!status_.ok()) return status_;
  if (std::fflush(f_) != 0 || ::fsync(::fileno(f_)) != 0) {
    const int err = errno;  // a full disk is the caller's to report as such
    status_ = (err == ENOSPC || err == EDQUOT ? absl::ResourceExhaustedError : absl::InternalError)(
        absl::StrCat(tmp_path_, ": flush failed: ", std::strerror(err)));
    return status_;
  }
  std::fclose(f_);
  f_ = nullptr;
  if (std::rename(tmp_path_.c_str(), path_.c_str()) != 0) {
    status_ = absl::InternalError(
        absl::StrCat("rename ", tmp_path_, " -> ", path_, ": ", std::strerror(errno)));
    return status_;
  }
  committed_ = true;
  return absl::OkStatus();
}

int RemoveStaleTempFiles(const std::string& dir) {
  int removed = 0;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.path().filename().string().find(".tmp.") != std::string::npos) {
      std::filesystem::remove(e.path(), ec);
      ++removed;
    }
  }
  return removed;
}

}  // namespace ilot::util
