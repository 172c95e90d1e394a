// LUT file (common/lut, LutFile::Open: the header, the index and the varint runs), used as
// `ilotctl lut info` and the cspace service (cspace::RunSource) use it: whatever Open accepts
// must be safe to read in full, with every run inside the C-space.
//
// Input: one mode byte, then the file. Mode bit 0 set: the fuzzer's bytes get a correct body
// and header checksum before they are written, so that mutations reach the structural checks
// behind the checksums (a hostile file has correct checksums; a corrupt one does not).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "fuzz_util.h"
#include "ilot/cspace/run_source.h"
#include "ilot/lut/lut_file.h"
#include "ilot/util/hash.h"

namespace {

void Fail(const char* what) {
  std::fprintf(stderr, "lut_file_fuzz: Open accepted a file with %s\n", what);
  std::abort();
}

void Check(const ilot::lut::LutFile& f) {
  const ilot::lut::FileHeader& h = f.header();
  // What `lut info` prints.
  if (::strnlen(h.robot, sizeof h.robot) == sizeof h.robot) Fail("an unterminated robot name");
  if (::strnlen(h.builder, sizeof h.builder) == sizeof h.builder)
    Fail("an unterminated builder name");
  (void)f.content_hash_hex();
  const ilot::grid::WorkspaceGrid g = f.grid();
  const std::vector<int> dims = f.cspace_dims();
  if (g.Cells() < 0 || static_cast<uint64_t>(g.Cells()) != h.wcells)
    Fail("grid dims that do not give wcells");
  uint64_t ccells = 1;
  for (int d : dims) {
    if (d <= 0) Fail("a C-space dimension <= 0");
    ccells *= static_cast<uint64_t>(d);
  }
  if (dims.empty() || ccells != h.ccells) Fail("C-space dims that do not give ccells");
  // Every cell's runs, as CSpaceProjection walks them.
  for (uint64_t c = h.shard_begin; c < h.shard_end; ++c) {
    f.ForEachRun(c, [&](uint32_t start, uint32_t len) {
      if (uint64_t{start} + len > h.ccells) Fail("a run outside the C-space");
    });
  }
}

// As the cspace service reads a complete LUT.
void Serve(ilot::lut::LutFile f) {
  auto src = ilot::cspace::RunSource::FromFile(std::move(f));
  if (!src.ok()) return;
  for (int64_t c = 0; c < src->grid().Cells(); ++c)
    (void)src->ForEachRun(c, [](uint32_t, uint32_t) {});
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static ilot::fuzz::ScratchFile scratch(".lut");
  if (size < 1) return 0;
  std::vector<uint8_t> file(data + 1, data + size);
  if ((data[0] & 1) && file.size() >= sizeof(ilot::lut::FileHeader)) {
    ilot::lut::FileHeader h;
    std::memcpy(&h, file.data(), sizeof h);
    h.body_checksum = ilot::util::Checksum64(file.data() + sizeof h, file.size() - sizeof h);
    h.header_checksum =
        ilot::util::Checksum64(&h, offsetof(ilot::lut::FileHeader, header_checksum));
    std::memcpy(file.data(), &h, sizeof h);
  }
  const std::string& path = scratch.Write(file.data(), file.size());
  auto f = ilot::lut::LutFile::Open(path);
  if (!f.ok()) return 0;
  Check(*f);
  if (f->complete()) Serve(*std::move(f));
  return 0;
}
