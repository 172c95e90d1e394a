#include "ilot/cspace/run_source.h"

#include "absl/strings/str_cat.h"

namespace ilot::cspace {

absl::StatusOr<RunSource> RunSource::Open(const std::string& path,
                                          const std::optional<std::array<uint8_t, 32>>& expected) {
  auto file = lut::LutFile::Open(path, expected);
  if (!file.ok()) return file.status();
  return FromFile(*std::move(file));
}

absl::StatusOr<RunSource> RunSource::FromFile(lut::LutFile file) {
  if (!file.complete()) {
    return absl::FailedPreconditionError(
        absl::StrCat(file.path(), ": a LUT shard (cells ", file.header().shard_begin, "..",
                     file.header().shard_end, "), merge the shards first"));
  }
  RunSource s;
  s.grid_ = file.grid();
  s.dims_ = file.cspace_dims();
  s.ccells_ = file.header().ccells;
  s.file_.emplace(std::move(file));
  return s;
}

RunSource RunSource::FromProjector(const robot::RobotModel& robot, const grid::WorkspaceGrid& grid,
                                   lut::BodySelection bodies) {
  RunSource s;
  s.grid_ = grid;
  s.dims_ = robot.CSpaceDims();
  s.projector_ = std::make_unique<lut::CellProjector>(robot, grid, bodies);
  s.ccells_ = s.projector_->CSpaceCells();
  s.begin_.assign(static_cast<size_t>(grid.Cells()), -1);
  s.end_.assign(static_cast<size_t>(grid.Cells()), -1);
  return s;
}

absl::StatusOr<RunSource> RunSource::FromRuns(const grid::WorkspaceGrid& grid,
                                              std::vector<int> cspace_dims,
                                              const std::vector<std::vector<lut::Run>>& runs) {
  if (static_cast<int64_t>(runs.size()) != grid.Cells()) {
    return absl::InvalidArgumentError(
        absl::StrCat("run table has ", runs.size(), " cells, grid ", grid.Cells()));
  }
  RunSource s;
  s.grid_ = grid;
  s.ccells_ = 1;
  for (int d : cspace_dims) s.ccells_ *= static_cast<uint64_t>(d);
  s.dims_ = std::move(cspace_dims);
  s.begin_.resize(runs.size());
  s.end_.resize(runs.size());
  for (size_t c = 0; c < runs.size(); ++c) {
    s.begin_[c] = static_cast<int64_t>(s.runs_.size());
    for (const lut::Run& r : runs[c]) {
      if (r.length == 0 || uint64_t{r.start} + r.length > s.ccells_) {
        return absl::InvalidArgumentError(absl::StrCat(
            "cell ", c, ": run [", r.start, ", +", r.length, ") outside ", s.ccells_, " C-cells"));
      }
      s.runs_.push_back(r);
    }
    s.end_[c] = static_cast<int64_t>(s.runs_.size());
  }
  return s;
}

const char* RunSource::kind() const {
  if (file_) return "file";
  return projector_ ? "projector" : "table";
}

void RunSource::Memoise(int64_t cell) {
  scratch_.clear();
  projector_->Project(cell, scratch_);
  const auto c = static_cast<size_t>(cell);
  begin_[c] = static_cast<int64_t>(runs_.size());
  runs_.insert(runs_.end(), scratch_.begin(), scratch_.end());
  end_[c] = static_cast<int64_t>(runs_.size());
}

absl::StatusOr<std::vector<lut::Run>> RunSource::Runs(int64_t cell) {
  std::vector<lut::Run> out;
  if (auto st = ForEachRun(cell,
                           [&](uint32_t s, uint32_t l) {
                             out.push_back({s, l});
                           });
      !st.ok()) {
    return st;
  }
  return out;
}

absl::Status RunSource::OutsideGrid(int64_t cell) const {
  return absl::InvalidArgumentError(
      absl::StrCat("workspace cell ", cell, " is outside the grid of ", grid_.Cells(), " cells"));
}

}  // namespace ilot::cspace
