// The LUT file: for every workspace cell, its C-obstacle as runs of flat C-cell indices.
//
// Layout (little-endian), format version 1:
//   [0, 512)            FileHeader (magic "ILOTLUT\0", version, content hash, grid, C dims,
//                       shard range, section offsets, counts, body checksum, header checksum)
//   [512, index_offset) data: per cell, its runs as LEB128 varint pairs (gap from the previous
//                       run's end, length - 1), cells in flat order
//   [index_offset, end) index: (cells in shard + 1) uint64 offsets into data
// The body checksum (XXH3-64) covers [512, end); the header checksum covers the header. The file
// is used in place through mmap; nothing is copied. Build statistics (seconds, threads) live in a
// side file "<path>.json", so that a sharded build merges into the very same bytes.
//
//   auto lut = ilot::lut::LutFile::Open("baxter.lut");
//   lut->ForEachRun(cell, [&](uint32_t start, uint32_t len) { ... });
#pragma once
#include <array>
#include <cstdint>
#include <cstring>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "ilot/grid/workspace_grid.h"
#include "ilot/lut/cell_projector.h"
#include "ilot/robot/robot_model.h"
#include "ilot/util/mapped_file.h"
#include "ilot/util/progress.h"

namespace ilot::lut {

inline constexpr uint32_t kFormatVersion = 1;
inline constexpr char kBuilderVersion[] = "ilot-lut-1";

#pragma pack(push, 1)
struct FileHeader {
  char magic[8];
  uint32_t version;
  uint32_t header_bytes;
  uint8_t content_hash[32];
  double grid_origin[3];
  double grid_cell;
  uint32_t grid_dims[3];
  uint32_t c_rank;
  uint32_t c_dims[6];
  uint64_t wcells;
  uint64_t ccells;
  uint64_t shard_begin;  ///< first workspace cell stored
  uint64_t shard_end;    ///< one past the last (a complete LUT: 0 .. wcells)
  uint64_t index_offset;
  uint64_t index_bytes;
  uint64_t data_bytes;
  uint64_t total_runs;
  uint64_t nonempty_cells;
  uint64_t body_checksum;
  char builder[16];
  char robot[64];
  uint8_t reserved[512 - 8 - 4 - 4 - 32 - 24 - 8 - 12 - 4 - 24 - 8 * 10 - 16 - 64 - 8];
  uint64_t header_checksum;
};
#pragma pack(pop)
static_assert(sizeof(FileHeader) == 512);

/// SHA-256 over everything that determines a LUT's bytes: builder version, the robot model
/// (with attached parts), the body selection and the workspace grid.
std::array<uint8_t, 32> ContentHash(const robot::RobotModel& robot, const grid::WorkspaceGrid& grid,
                                    BodySelection bodies);
std::string ContentHashHex(const robot::RobotModel& robot, const grid::WorkspaceGrid& grid,
                           BodySelection bodies);

struct BuildOptions {
  grid::WorkspaceGrid grid;
  BodySelection bodies;
  int threads = 2;
  int shard_index = 0;  ///< build slice shard_index of shard_count (contiguous cell ranges)
  int shard_count = 1;
  util::Progress* progress = nullptr;  ///< optional; its total is set to the cells to build
};

struct BuildStats {
  uint64_t cells = 0;
  uint64_t runs = 0;
  uint64_t file_bytes = 0;
  double seconds = 0;
  int threads = 0;
};

/// Cell range [begin, end) of shard i of n.
std::pair<uint64_t, uint64_t> ShardRange(uint64_t wcells, int index, int count);

/// Builds the LUT (or one shard of it) and writes it crash-safely to `path`.
absl::StatusOr<BuildStats> BuildLut(const robot::RobotModel& robot, const BuildOptions& options,
                                    const std::string& path);

/// Joins shard files (any order) into one complete LUT, byte-identical to a single build.
absl::Status MergeLutShards(const std::vector<std::string>& shard_paths, const std::string& path);

/// The "<lut>.json" side file: build statistics and metadata beside a LUT, one JSON object
///   {"robot":"ur5e","content_hash":"ab12..","grid_dims":[72,72,68],"cell_m":0.025,
///    "cspace_dims":[36,36,36],"runs":123,"bytes":4567,"build_seconds":1.234,"threads":2}
/// written by WriteSideFile and read back by ReadSideFile (ilotctl lut info, the lut-job cache).
struct SideFile {
  std::string robot;
  std::string content_hash;  ///< hex
  std::array<int, 3> grid_dims{0, 0, 0};
  double cell_m = 0;
  std::vector<int> cspace_dims;
  uint64_t runs = 0;
  uint64_t bytes = 0;
  double build_seconds = 0;
  int threads = 0;
};

/// The side file's text (one line of JSON) for `side`.
std::string SideFileJson(const SideFile& side);
/// Parses a side file's text; `source` names it in errors (file:line:column, the field).
/// InvalidArgument for malformed JSON, a missing or unknown field, or a value of the wrong type.
absl::StatusOr<SideFile> ParseSideFile(const std::string& text, const std::string& source);
/// Writes the "<path>.json" side file with build statistics and metadata of the LUT at path.
absl::Status WriteSideFile(const std::string& lut_path, const BuildStats& stats);
/// Reads "<lut_path>.json": NotFound when there is none, else as ParseSideFile.
absl::StatusOr<SideFile> ReadSideFile(const std::string& lut_path);

class LutFile {
 public:
  /// Maps and validates a LUT: magic, version, header checksum, sizes (truncation), body
  /// checksum, and — when given — the expected content hash. Errors say what is wrong.
  static absl::StatusOr<LutFile> Open(const std::string& path,
                                      const std::optional<std::array<uint8_t, 32>>& expected = {},
                                      bool verify_body = true);

  [[nodiscard]] const FileHeader& header() const { return *header_; }
  [[nodiscard]] std::string content_hash_hex() const;
  [[nodiscard]] grid::WorkspaceGrid grid() const;
  [[nodiscard]] std::vector<int> cspace_dims() const;
  [[nodiscard]] bool complete() const {
    return header_->shard_begin == 0 && header_->shard_end == header_->wcells;
  }
  [[nodiscard]] uint64_t file_bytes() const { return file_.bytes().size(); }

  /// Calls fn(start, length) for each run of `cell` (flat workspace index, inside the shard).
  template <typename Fn>
  void ForEachRun(uint64_t cell, Fn&& fn) const {
    const uint64_t local = cell - header_->shard_begin;
    const uint8_t* p = data_ + IndexAt(local);
    const uint8_t* end = data_ + IndexAt(local + 1);
    uint32_t pos = 0;
    while (p < end) {
      const uint32_t gap = ReadVarint(p);
      const uint32_t len = ReadVarint(p) + 1;
      pos += gap;
      fn(pos, len);
      pos += len;
    }
  }
  [[nodiscard]] std::vector<Run> Runs(uint64_t cell) const;
  /// The encoded runs of `cell` (inside the shard), as stored.
  [[nodiscard]] std::span<const uint8_t> CellData(uint64_t cell) const {
    const uint64_t local = cell - header_->shard_begin;
    return {data_ + IndexAt(local), data_ + IndexAt(local + 1)};
  }
  [[nodiscard]] uint64_t CellBytes(uint64_t cell) const {
    const uint64_t local = cell - header_->shard_begin;
    return IndexAt(local + 1) - IndexAt(local);
  }
  [[nodiscard]] const std::string& path() const { return file_.path(); }

  static uint32_t ReadVarint(const uint8_t*& p) {
    uint32_t v = 0;
    int shift = 0;
    while (true) {
      const uint8_t b = *p++;
      v |= static_cast<uint32_t>(b & 0x7F) << shift;
      if ((b & 0x80) == 0) return v;
      shift += 7;
    }
  }

 private:
  /// Entry i of the index. The index follows the variable-length data, so it is not 8-byte
  /// aligned: read it bytewise (one unaligned load), never through a uint64_t pointer.
  [[nodiscard]] uint64_t IndexAt(uint64_t i) const {
    uint64_t v;
    std::memcpy(&v, index_ + i * sizeof v, sizeof v);
    return v;
  }

  util::MappedFile file_;
  const FileHeader* header_ = nullptr;
  const uint8_t* data_ = nullptr;
  const uint8_t* index_ = nullptr;  ///< (cells in shard + 1) little-endian uint64 offsets
};

/// Appends the varint encoding of runs (sorted, non-overlapping) to out.
void EncodeRuns(const std::vector<Run>& runs, std::vector<uint8_t>& out);

}  // namespace ilot::lut
