// .ilotlog recordings (common/scenario, RawlogReader): Open, the recorded scenario, then every
// record until the end or the first error, as `ilotctl scenario replay` reads them.
//
// Input: one mode byte, then the file. Mode bit 0 set: the header checksum and every record's
// payload checksum are made correct before the file is written, so that mutations reach the
// payload decoder (see lut_file_fuzz.cc).
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "fuzz_util.h"
#include "ilot/scenario/rawlog.h"
#include "ilot/util/hash.h"

namespace {

bool ReadU64(const std::vector<uint8_t>& f, size_t at, uint64_t* v) {
  if (at > f.size() || f.size() - at < sizeof *v) return false;
  std::memcpy(v, f.data() + at, sizeof *v);
  return true;
}

// Rewrites the checksums of the header and of each complete record (rawlog.h "Format").
void FixChecksums(std::vector<uint8_t>& f) {
  size_t at = 16;  // magic, version, zero
  ilot::util::Checksum64Stream sum;
  for (int i = 0; i < 3; ++i) {
    uint64_t n = 0;
    if (!ReadU64(f, at, &n) || n > f.size() - at - 8) return;
    sum.Update(f.data() + at + 8, n);
    at += 8 + n;
  }
  if (at + 8 > f.size()) return;
  const uint64_t digest = sum.Digest();
  std::memcpy(f.data() + at, &digest, 8);
  at += 8;
  while (at + 20 <= f.size()) {  // u32 tag | u64 n | u64 sum | payload
    uint64_t n = 0;
    (void)ReadU64(f, at + 4, &n);
    if (n > f.size() - at - 20) return;
    const uint64_t s = ilot::util::Checksum64(f.data() + at + 20, n);
    std::memcpy(f.data() + at + 12, &s, 8);
    at += 20 + n;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static ilot::fuzz::ScratchFile scratch(".ilotlog");
  if (size < 1) return 0;
  std::vector<uint8_t> file(data + 1, data + size);
  if (data[0] & 1) FixChecksums(file);
  auto r = ilot::scenario::RawlogReader::Open(scratch.Write(file.data(), file.size()));
  if (!r.ok()) return 0;
  (void)(*r)->LoadScenario();
  for (int i = 0; i < 10000; ++i) {
    auto b = (*r)->Next();
    if (!b.ok() || !b->has_value()) break;
  }
  return 0;
}
