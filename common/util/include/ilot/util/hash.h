// Content hashing: SHA-256 (identity of a LUT's inputs) and XXH3-64 (fast body checksums).
//   ilot::util::Sha256 h; h.Update(robot_text); h.Update(grid_bytes); std::string id =
//   h.HexDigest();
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

namespace ilot::util {

class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void Update(std::string_view bytes);
  void Update(const void* data, size_t size);
  /// Finalises; the object must not be updated afterwards.
  std::array<uint8_t, 32> Digest();
  std::string HexDigest();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

std::string ToHex(std::span<const uint8_t> bytes);

/// XXH3 64-bit checksum of a byte range.
uint64_t Checksum64(const void* data, size_t size);

/// Streaming XXH3-64.
class Checksum64Stream {
 public:
  Checksum64Stream();
  ~Checksum64Stream();
  Checksum64Stream(const Checksum64Stream&) = delete;
  Checksum64Stream& operator=(const Checksum64Stream&) = delete;
  void Update(const void* data, size_t size);
  uint64_t Digest() const;

 private:
  void* state_;
};

}  // namespace ilot::util
