#include "ilot/lut/lut_file.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "ilot/util/atomic_file.h"
#include "ilot/util/clock.h"
#include "ilot/util/hash.h"
#include "ilot/util/status_macros.h"
#include "ilot/util/text_file.h"
#include "ilot/util/yaml_reader.h"

namespace ilot::lut {
namespace {

constexpr char kMagic[8] = {'I', 'L', 'O', 'T', 'L', 'U', 'T', '\0'};
constexpr uint64_t kChunkCells = 512;

void PutVarint(uint32_t v, std::vector<uint8_t>& out) {
  while (v >= 0x80) {
    out.push_back(static_cast<uint8_t>(v | 0x80));
    v >>= 7;
  }
  out.push_back(static_cast<uint8_t>(v));
}

grid::WorkspaceGrid GridOf(const FileHeader& h) {
  grid::WorkspaceGrid g;
  g.origin_0 = {h.grid_origin[0], h.grid_origin[1], h.grid_origin[2]};
  g.cell_m = h.grid_cell;
  g.dims = {static_cast<int>(h.grid_dims[0]), static_cast<int>(h.grid_dims[1]),
            static_cast<int>(h.grid_dims[2])};
  return g;
}

uint64_t HeaderChecksum(const FileHeader& h) {
  return util::Checksum64(&h, offsetof(FileHeader, header_checksum));
}

FileHeader MakeHeader(const robot::RobotModel& robot, const grid::WorkspaceGrid& grid,
                      BodySelection bodies, uint64_t begin, uint64_t end) {
  FileHeader h{};
  std::memcpy(h.magic, kMagic, sizeof kMagic);
  h.version = kFormatVersion;
  h.header_bytes = sizeof(FileHeader);
  const auto hash = ContentHash(robot, grid, bodies);
  std::memcpy(h.content_hash, hash.data(), hash.size());
  for (int i = 0; i < 3; ++i) {
    h.grid_origin[i] = grid.origin_0[i];
    h.grid_dims[i] = static_cast<uint32_t>(grid.dims[static_cast<size_t>(i)]);
  }
  h.grid_cell = grid.cell_m;
  const auto dims = robot.CSpaceDims();
  h.c_rank = static_cast<uint32_t>(dims.size());
  for (size_t i = 0; i < dims.size(); ++i) h.c_dims[i] = static_cast<uint32_t>(dims[i]);
  h.wcells = static_cast<uint64_t>(grid.Cells());
  h.ccells = static_cast<uint64_t>(robot.CSpaceCells());
  h.shard_begin = begin;
  h.shard_end = end;
  std::strncpy(h.builder, kBuilderVersion, sizeof h.builder - 1);
  std::strncpy(h.robot, robot.name().c_str(), sizeof h.robot - 1);
  return h;
}

// Writes a zeroed header, then each cell's encoded runs in cell order (AddCell), then the index;
// Finish() fills in and rewrites the header, checksums included, and commits the file.
class LutWriter {
 public:
  LutWriter(const std::string& path, FileHeader header) : w_(path), h_(header) {
    const FileHeader zero{};
    w_.Write(&zero, sizeof zero);
    index_.push_back(0);
  }
  void AddCell(const uint8_t* bytes, size_t n, uint64_t runs) {
    w_.Write(bytes, n);
    sum_.Update(bytes, n);
    data_bytes_ += n;
    index_.push_back(data_bytes_);
    h_.total_runs += runs;
    if (n > 0) ++h_.nonempty_cells;
  }
  absl::StatusOr<uint64_t> Finish() {
    h_.index_offset = sizeof(FileHeader) + data_bytes_;
    h_.index_bytes = index_.size() * sizeof(uint64_t);
    h_.data_bytes = data_bytes_;
    w_.Write(index_.data(), h_.index_bytes);
    sum_.Update(index_.data(), h_.index_bytes);
    h_.body_checksum = sum_.Digest();
    h_.header_checksum = HeaderChecksum(h_);
    w_.WriteAt(0, &h_, sizeof h_);
    const uint64_t size = w_.size();
    if (auto st = w_.Commit(); !st.ok()) return st;
    return size;
  }

 private:
  util::AtomicFileWriter w_;
  FileHeader h_;
  util::Checksum64Stream sum_;
  uint64_t data_bytes_ = 0;
  std::vector<uint64_t> index_;
};

}  // namespace

void EncodeRuns(const std::vector<Run>& runs, std::vector<uint8_t>& out) {
  uint32_t pos = 0;
  for (const Run& r : runs) {
    PutVarint(r.start - pos, out);
    PutVarint(r.length - 1, out);
    pos = r.start + r.length;
  }
}

std::array<uint8_t, 32> ContentHash(const robot::RobotModel& robot, const grid::WorkspaceGrid& grid,
                                    BodySelection bodies) {
  util::Sha256 h;
  h.Update(absl::StrCat(kBuilderVersion, "\n", robot.CanonicalText()));
  h.Update(
      absl::StrFormat("bodies robot=%d parts=%d\n", bodies.robot ? 1 : 0, bodies.parts ? 1 : 0));
  h.Update(absl::StrFormat("grid %.17g %.17g %.17g %.17g %d %d %d\n", grid.origin_0.x(),
                           grid.origin_0.y(), grid.origin_0.z(), grid.cell_m, grid.dims[0],
                           grid.dims[1], grid.dims[2]));
  return h.Digest();
}

std::string ContentHashHex(const robot::RobotModel& robot, const grid::WorkspaceGrid& grid,
                           BodySelection bodies) {
  const auto d = ContentHash(robot, grid, bodies);
  return util::ToHex(d);
}

std::pair<uint64_t, uint64_t> ShardRange(uint64_t wcells, int index, int count) {
  const uint64_t n = static_cast<uint64_t>(count), i = static_cast<uint64_t>(index);
  return {wcells * i / n, wcells * (i + 1) / n};
}

absl::StatusOr<BuildStats> BuildLut(const robot::RobotModel& robot, const BuildOptions& options,
                                    const std::string& path) {
  const auto& grid = options.grid;
  if (grid.Cells() <= 0 || !(grid.cell_m > 0)) {
    return absl::InvalidArgumentError("workspace grid is empty or has a non-positive cell edge");
  }
  if (options.shard_count < 1 || options.shard_index < 0 ||
      options.shard_index >= options.shard_count) {
    return absl::InvalidArgumentError(
        absl::StrFormat("bad shard %d/%d", options.shard_index, options.shard_count));
  }
  if (robot.CSpaceCells() >= (int64_t{1} << 32)) {
    return absl::InvalidArgumentError("C-space too large for 32-bit run indices");
  }
  const util::Clock& clock = util::RealClock::Instance();  // build seconds: wall time
  const int64_t t0 = clock.MonotonicNs();
  // Plain variables, not a structured binding: lambdas below capture them (clang 14, the fuzz
  // build's compiler, cannot capture structured bindings).
  const auto range =
      ShardRange(static_cast<uint64_t>(grid.Cells()), options.shard_index, options.shard_count);
  const uint64_t begin = range.first, end = range.second;
  const CellProjector projector(robot, grid, options.bodies);
  LutWriter writer(path, MakeHeader(robot, grid, options.bodies, begin, end));
  if (options.progress != nullptr) options.progress->SetTotal(end - begin);

  // Workers take chunks in order; the writer appends them in order. Workers may run ahead of the
  // writer by at most `kMaxAhead` chunks (bounded memory).
  struct Chunk {
    std::vector<uint8_t> bytes;
    std::vector<uint32_t> cell_bytes;
    std::vector<uint32_t> cell_runs;
  };
  const uint64_t n_chunks = (end - begin + kChunkCells - 1) / kChunkCells;
  const uint64_t kMaxAhead = 64;
  std::mutex mu;
  std::condition_variable cv;
  std::map<uint64_t, Chunk> done;
  uint64_t next_to_write = 0;
  std::atomic<uint64_t> next_chunk{0};
  const int threads = std::max(1, options.threads);
  auto work = [&] {
    std::vector<Run> runs;
    while (true) {
      const uint64_t c = next_chunk.fetch_add(1);
      if (c >= n_chunks) return;
      {
        std::unique_lock<std::mutex> lock(mu);
        cv.wait(lock, [&] { return c < next_to_write + kMaxAhead; });
      }
      Chunk ch;
      const uint64_t cb = begin + c * kChunkCells, ce = std::min(end, cb + kChunkCells);
      for (uint64_t cell = cb; cell < ce; ++cell) {
        runs.clear();
        projector.Project(static_cast<int64_t>(cell), runs);
        const size_t before = ch.bytes.size();
        EncodeRuns(runs, ch.bytes);
        ch.cell_bytes.push_back(static_cast<uint32_t>(ch.bytes.size() - before));
        ch.cell_runs.push_back(static_cast<uint32_t>(runs.size()));
      }
      if (options.progress != nullptr) options.progress->Add(ce - cb);
      {
        std::lock_guard<std::mutex> lock(mu);
        done.emplace(c, std::move(ch));
      }
      cv.notify_all();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(work);
  BuildStats stats;
  for (uint64_t c = 0; c < n_chunks; ++c) {
    Chunk ch;
    {
      std::unique_lock<std::mutex> lock(mu);
      cv.wait(lock, [&] { return done.count(c) != 0; });
      ch = std::move(done[c]);
      done.erase(c);
      next_to_write = c + 1;
    }
    cv.notify_all();
    size_t off = 0;
    for (size_t i = 0; i < ch.cell_bytes.size(); ++i) {
      writer.AddCell(ch.bytes.data() + off, ch.cell_bytes[i], ch.cell_runs[i]);
      off += ch.cell_bytes[i];
      stats.runs += ch.cell_runs[i];
    }
  }
  for (auto& t : pool) t.join();
  auto size = writer.Finish();
  if (!size.ok()) return size.status();
  stats.cells = end - begin;
  stats.file_bytes = *size;
  stats.threads = threads;
  stats.seconds = clock.MsSince(t0) * 1e-3;
  return stats;
}

absl::Status MergeLutShards(const std::vector<std::string>& shard_paths, const std::string& path) {
  if (shard_paths.empty()) return absl::InvalidArgumentError("merge: no shard files given");
  std::vector<LutFile> shards;
  for (const auto& p : shard_paths) {
    auto f = LutFile::Open(p);
    if (!f.ok()) return f.status();
    shards.push_back(*std::move(f));
  }
  std::sort(shards.begin(), shards.end(), [](const LutFile& a, const LutFile& b) {
    return a.header().shard_begin < b.header().shard_begin;
  });
  const FileHeader& h0 = shards.front().header();
  uint64_t expect = 0;
  for (const auto& s : shards) {
    const FileHeader& h = s.header();
    if (std::memcmp(h.content_hash, h0.content_hash, sizeof h.content_hash) != 0) {
      return absl::FailedPreconditionError(absl::StrCat("merge: ", s.path(),
                                                        " belongs to another LUT (content hash ",
                                                        s.content_hash_hex(), ")"));
    }
    if (h.shard_begin != expect) {
      return absl::FailedPreconditionError(absl::StrFormat(
          "merge: shards do not cover the grid: expected a shard starting at cell %d, got %s at %d",
          expect, s.path(), h.shard_begin));
    }
    expect = h.shard_end;
  }
  if (expect != h0.wcells) {
    return absl::FailedPreconditionError(
        absl::StrFormat("merge: shards end at cell %d of %d", expect, h0.wcells));
  }
  FileHeader h = h0;
  h.shard_begin = 0;
  h.shard_end = h0.wcells;
  h.total_runs = h.nonempty_cells = h.body_checksum = h.header_checksum = 0;
  h.index_offset = h.index_bytes = h.data_bytes = 0;
  LutWriter writer(path, h);
  for (const auto& s : shards) {
    for (uint64_t cell = s.header().shard_begin; cell < s.header().shard_end; ++cell) {
      uint64_t runs = 0;
      s.ForEachRun(cell, [&](uint32_t, uint32_t) { ++runs; });
      const auto data = s.CellData(cell);
      writer.AddCell(data.data(), data.size(), runs);
    }
  }
  auto size = writer.Finish();
  return size.ok() ? absl::OkStatus() : size.status();
}

namespace {

std::string JsonEscape(const std::string& s) {
  std::string out;
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20) {
      absl::StrAppendFormat(&out, "\\u%04x", c);
    } else {
      out += ch;
    }
  }
  return out;
}

}  // namespace

std::string SideFileJson(const SideFile& side) {
  std::string dims;
  for (size_t i = 0; i < side.cspace_dims.size(); ++i)
    absl::StrAppend(&dims, i ? "," : "", side.cspace_dims[i]);
  return absl::StrFormat(
      "{\"robot\":\"%s\",\"content_hash\":\"%s\",\"grid_dims\":[%d,%d,%d],\"cell_m\":%.6g,"
      "\"cspace_dims\":[%s],\"runs\":%d,\"bytes\":%d,\"build_seconds\":%.3f,\"threads\":%d}\n",
      JsonEscape(side.robot), side.content_hash, side.grid_dims[0], side.grid_dims[1],
      side.grid_dims[2], side.cell_m, dims, side.runs, side.bytes, side.build_seconds,
      side.threads);
}

absl::StatusOr<SideFile> ParseSideFile(const std::string& text, const std::string& source) {
  // JSON is YAML flow syntax: the project's one YAML reader checks every field's type.
  return util::ReadYaml<SideFile>(
      text, source,
      [](const util::YamlReader& rd, const YAML::Node& root) -> absl::StatusOr<SideFile> {
        ILOT_RETURN_IF_ERROR(rd.Keys(root, "side file",
                                     {"robot", "content_hash", "grid_dims", "cell_m", "cspace_dims",
                                      "runs", "bytes", "build_seconds", "threads"}));
        SideFile s;
        ILOT_ASSIGN_OR_RETURN(s.robot, rd.String(root, "robot", "side file", std::nullopt));
        ILOT_ASSIGN_OR_RETURN(s.content_hash,
                              rd.String(root, "content_hash", "side file", std::nullopt));
        auto count = [&](const YAML::Node& n, const std::string& f) -> absl::StatusOr<double> {
          double v = 0;
          ILOT_ASSIGN_OR_RETURN(v, rd.NumberAt(n, f));
          if (v < 0 || v != std::floor(v) || v > 9.007199254740992e15) {
            return rd.Error(n, f, "expected a count (an integer >= 0)");
          }
          return v;
        };
        std::vector<double> g, c;
        ILOT_ASSIGN_OR_RETURN(g, rd.List(root, "grid_dims", "side file", 3));
        ILOT_ASSIGN_OR_RETURN(c, rd.List(root, "cspace_dims", "side file", 0));
        for (size_t i = 0; i < g.size() + c.size(); ++i) {
          const bool grid_dim = i < g.size();
          const size_t k = grid_dim ? i : i - g.size();
          const std::string f =
              absl::StrCat("side file.", grid_dim ? "grid_dims[" : "cspace_dims[", k, "]");
          double v = 0;
          ILOT_ASSIGN_OR_RETURN(v, count(root[grid_dim ? "grid_dims" : "cspace_dims"][k], f));
          if (v > std::numeric_limits<int>::max()) return rd.Error(root, f, "too large");
          if (grid_dim) {
            s.grid_dims[k] = static_cast<int>(v);
          } else {
            s.cspace_dims.push_back(static_cast<int>(v));
          }
        }
        ILOT_ASSIGN_OR_RETURN(s.cell_m, rd.Positive(root, "cell_m", "side file", std::nullopt));
        double runs = 0, bytes = 0, threads = 0;
        ILOT_ASSIGN_OR_RETURN(runs, count(root["runs"], "side file.runs"));
        ILOT_ASSIGN_OR_RETURN(bytes, count(root["bytes"], "side file.bytes"));
        ILOT_ASSIGN_OR_RETURN(threads, count(root["threads"], "side file.threads"));
        s.runs = static_cast<uint64_t>(runs);
        s.bytes = static_cast<uint64_t>(bytes);
        s.threads = static_cast<int>(std::min(threads, 1e6));
        ILOT_ASSIGN_OR_RETURN(s.build_seconds,
                              rd.Number(root, "build_seconds", "side file", std::nullopt));
        if (s.build_seconds < 0) {
          return rd.Error(root["build_seconds"], "side file.build_seconds", "must be >= 0");
        }
        return s;
      });
}

absl::Status WriteSideFile(const std::string& lut_path, const BuildStats& stats) {
  auto lut = LutFile::Open(lut_path, std::nullopt, /*verify_body=*/false);
  if (!lut.ok()) return lut.status();
  const FileHeader& h = lut->header();
  SideFile side;
  side.robot = h.robot;
  side.content_hash = lut->content_hash_hex();
  for (int i = 0; i < 3; ++i) side.grid_dims[i] = static_cast<int>(h.grid_dims[i]);
  side.cell_m = h.grid_cell;
  for (uint32_t i = 0; i < h.c_rank; ++i) side.cspace_dims.push_back(static_cast<int>(h.c_dims[i]));
  side.runs = h.total_runs;
  side.bytes = lut->file_bytes();
  side.build_seconds = stats.seconds;
  side.threads = stats.threads;
  const std::string json = SideFileJson(side);
  util::AtomicFileWriter w(lut_path + ".json");
  w.Write(json.data(), json.size());
  return w.Commit();
}

absl::StatusOr<SideFile> ReadSideFile(const std::string& lut_path) {
  const std::string path = lut_path + ".json";
  std::string text;
  ILOT_ASSIGN_OR_RETURN(text, util::ReadTextFile(path));
  return ParseSideFile(text, path);
}

absl::StatusOr<LutFile> LutFile::Open(const std::string& path,
                                      const std::optional<std::array<uint8_t, 32>>& expected,
                                      bool verify_body) {
  auto m = util::MappedFile::Open(path);
  if (!m.ok()) return m.status();
  LutFile f;
  f.file_ = *std::move(m);
  const auto bytes = f.file_.bytes();
  auto bad = [&](const std::string& why) {
    return absl::DataLossError(absl::StrCat(path, ": not a valid LUT: ", why));
  };
  if (bytes.size() < sizeof(FileHeader)) {
    return bad(absl::StrFormat("truncated: %d bytes, the header alone is %d", bytes.size(),
                               sizeof(FileHeader)));
  }
  const auto* h = reinterpret_cast<const FileHeader*>(bytes.data());
  if (std::memcmp(h->magic, kMagic, sizeof kMagic) != 0)
    return bad("wrong magic (not an ilot LUT file)");
  if (h->version != kFormatVersion) {
    return absl::FailedPreconditionError(
        absl::StrFormat("%s: LUT format version %d, this build reads version %d: rebuild the LUT",
                        path, h->version, kFormatVersion));
  }
  if (h->header_checksum != HeaderChecksum(*h))
    return bad("header checksum mismatch (corrupt header)");
  // The header's own consistency: a file with correct checksums may still be hostile.
  if (std::memchr(h->robot, '\0', sizeof h->robot) == nullptr ||
      std::memchr(h->builder, '\0', sizeof h->builder) == nullptr) {
    return bad("robot or builder name is not NUL-terminated");
  }
  if (auto st = grid::Validate(GridOf(*h)); !st.ok())
    return bad(absl::StrCat("grid: ", st.message()));
  if (h->wcells != static_cast<uint64_t>(GridOf(*h).Cells()))
    return bad(absl::StrFormat("wcells %d is not the grid's cell count", h->wcells));
  constexpr uint32_t kMaxRank = sizeof(FileHeader::c_dims) / sizeof(uint32_t);
  if (h->c_rank < 1 || h->c_rank > kMaxRank)
    return bad(absl::StrFormat("C-space rank %d outside 1..%d", h->c_rank, kMaxRank));
  uint64_t ccells = 1;
  for (uint32_t i = 0; i < h->c_rank; ++i) {
    if (h->c_dims[i] == 0 || ccells > (uint64_t{1} << 32) / h->c_dims[i])
      return bad(absl::StrFormat("C-space dimension %d: %d", i, h->c_dims[i]));
    ccells *= h->c_dims[i];
  }
  if (ccells != h->ccells || ccells >= (uint64_t{1} << 32))
    return bad(absl::StrFormat("ccells %d is not the product of the C-space dims", h->ccells));
  if (h->shard_end > h->wcells || h->shard_begin > h->shard_end) {
    return bad("inconsistent section sizes in the header");
  }
  if (h->data_bytes > bytes.size()) {  // also keeps the sizes below from overflowing
    return bad(absl::StrFormat("truncated: the header names %d data bytes, the file has %d",
                               h->data_bytes, bytes.size()));
  }
  const uint64_t cells = h->shard_end - h->shard_begin;  // <= kMaxCells: no overflow below
  const uint64_t want = sizeof(FileHeader) + h->data_bytes + (cells + 1) * sizeof(uint64_t);
  if (h->index_offset != sizeof(FileHeader) + h->data_bytes ||
      h->index_bytes != (cells + 1) * sizeof(uint64_t)) {
    return bad("inconsistent section sizes in the header");
  }
  if (bytes.size() != want) {
    return bad(absl::StrFormat("%s: expected %d bytes, the file has %d",
                               bytes.size() < want ? "truncated" : "trailing bytes", want,
                               bytes.size()));
  }
  if (verify_body && util::Checksum64(bytes.data() + sizeof(FileHeader),
                                      bytes.size() - sizeof(FileHeader)) != h->body_checksum) {
    return bad("body checksum mismatch (corrupt data)");
  }
  if (expected && std::memcmp(expected->data(), h->content_hash, 32) != 0) {
    return absl::FailedPreconditionError(absl::StrCat(
        path, ": LUT was built for other inputs (content hash ", util::ToHex({h->content_hash, 32}),
        ", expected ", util::ToHex(*expected), "): robot, tool, grid or builder differ"));
  }
  f.header_ = h;
  f.data_ = bytes.data() + sizeof(FileHeader);
  f.index_ = bytes.data() + h->index_offset;
  // Index sanity: monotone and inside the data section (cheap, catches corrupt offsets even when
  // the body checksum is skipped).
  if (f.IndexAt(0) != 0 || f.IndexAt(cells) != h->data_bytes)
    return bad("index does not span the data");
  for (uint64_t c = 0; c < cells; ++c) {
    if (f.IndexAt(c) > f.IndexAt(c + 1))
      return bad(absl::StrFormat("index not monotone at cell %d", h->shard_begin + c));
  }
  // With the body read anyway (checksum), decode it: every cell is whole (gap, length) varint
  // pairs of at most 5 bytes and 32 bits, and each run lies inside the C-space, so that
  // ForEachRun never reads past a cell or yields a C-cell beyond ccells.
  if (verify_body) {
    for (uint64_t c = 0; c < cells; ++c) {
      const uint8_t* p = f.data_ + f.IndexAt(c);
      const uint8_t* const end = f.data_ + f.IndexAt(c + 1);
      uint64_t pos = 0;
      while (p < end) {
        uint64_t v[2];
        for (uint64_t& x : v) {
          x = 0;
          for (int shift = 0;; shift += 7) {
            if (p == end || shift > 28)
              return bad(absl::StrFormat("cell %d: malformed run", h->shard_begin + c));
            x |= uint64_t{*p & 0x7Fu} << shift;
            if ((*p++ & 0x80) == 0) break;
          }
        }
        pos += v[0] + v[1] + 1;
        if (v[0] >= (uint64_t{1} << 32) || v[1] >= (uint64_t{1} << 32) || pos > h->ccells) {
          return bad(absl::StrFormat("cell %d: run outside the C-space of %d cells",
                                     h->shard_begin + c, h->ccells));
        }
      }
    }
  }
  return f;
}

std::string LutFile::content_hash_hex() const { return util::ToHex({header_->content_hash, 32}); }

grid::WorkspaceGrid LutFile::grid() const { return GridOf(*header_); }

std::vector<int> LutFile::cspace_dims() const {
  std::vector<int> d;
  for (uint32_t i = 0; i < header_->c_rank; ++i) d.push_back(static_cast<int>(header_->c_dims[i]));
  return d;
}

std::vector<Run> LutFile::Runs(uint64_t cell) const {
  std::vector<Run> out;
  ForEachRun(cell, [&](uint32_t s, uint32_t l) { out.push_back({s, l}); });
  return out;
}

}  // namespace ilot::lut
