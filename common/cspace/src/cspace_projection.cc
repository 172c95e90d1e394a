#include "ilot/cspace/cspace_projection.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "ilot/util/check.h"

namespace ilot::cspace {
namespace {

constexpr uint32_t kMax = 0xFFFF;

/// counts[start, start+len) += 1, recording the cells that cross 0 -> 1.
template <bool kChecked, typename TouchFn>
void Increment(uint16_t* count, std::unordered_map<uint32_t, uint32_t>& excess, uint32_t start,
               uint32_t len, TouchFn&& touch) {
  uint16_t* p = count + start;
  for (uint32_t i = 0; i < len; ++i) {
    const uint16_t v = p[i];
    if constexpr (kChecked) {
      if (v == kMax) [[unlikely]] {
        ++excess[start + i];
        continue;
      }
    }
    p[i] = static_cast<uint16_t>(v + 1);
    if (v == 0) [[unlikely]]
      touch(start + i);
  }
}

/// counts[start, start+len) -= 1, recording the cells that cross 1 -> 0.
template <bool kChecked, typename TouchFn>
void Decrement(uint16_t* count, std::unordered_map<uint32_t, uint32_t>& excess, uint32_t start,
               uint32_t len, TouchFn&& touch) {
  uint16_t* p = count + start;
  for (uint32_t i = 0; i < len; ++i) {
    const uint16_t v = p[i];
    if constexpr (kChecked) {
      if (v == kMax) [[unlikely]] {
        auto it = excess.find(start + i);
        if (it != excess.end()) {
          if (--it->second == 0) excess.erase(it);
          continue;
        }
      }
    }
    p[i] = static_cast<uint16_t>(v - 1);
    if (v == 1) [[unlikely]]
      touch(start + i);
  }
}

}  // namespace

CSpaceProjection::CSpaceProjection(std::shared_ptr<RunSource> robot) {
  ccells_ = robot->CSpaceCells();
  labels_.assign(static_cast<size_t>(robot->grid().Cells()), 0);
  obstacle_.count.assign(ccells_, 0);
  human_.count.assign(ccells_, 0);
  obstacle_out_.assign(ccells_, 0);
  human_out_.assign(ccells_, 0);
  touched_mark_.assign(ccells_, 0);
  sources_.push_back({std::move(robot), true});
}

absl::StatusOr<CSpaceProjection> CSpaceProjection::Create(std::shared_ptr<RunSource> robot) {
  if (robot == nullptr) return absl::InvalidArgumentError("null robot run source");
  if (robot->CSpaceCells() == 0 || robot->CSpaceCells() > UINT32_MAX) {
    return absl::InvalidArgumentError(
        absl::StrCat("unsupported C-space size ", robot->CSpaceCells()));
  }
  return CSpaceProjection(std::move(robot));
}

absl::StatusOr<int> CSpaceProjection::AddPart(std::shared_ptr<RunSource> part, bool enabled) {
  if (part == nullptr) return absl::InvalidArgumentError("null part run source");
  if (!(part->grid() == grid())) {
    return absl::InvalidArgumentError(
        "part source has a different workspace grid than the robot's");
  }
  if (part->cspace_dims() != cspace_dims()) {
    return absl::InvalidArgumentError("part source has a different C-space than the robot's");
  }
  sources_.push_back({std::move(part), false});
  const int id = parts();
  if (enabled) {
    auto st = SetPartEnabled(id, true);
    if (!st.ok()) return st;
  }
  return id;
}

bool CSpaceProjection::PartEnabled(int part) const {
  return part >= 1 && part <= parts() && sources_[static_cast<size_t>(part)].enabled;
}

absl::Status CSpaceProjection::SetPartEnabled(int part, bool enabled) {
  if (part < 1 || part > parts()) {
    return absl::InvalidArgumentError(absl::StrCat("no part ", part, " (", parts(), " parts)"));
  }
  const auto s = static_cast<size_t>(part);
  if (sources_[s].enabled == enabled) return absl::OkStatus();
  // Order matters for NeedsCheck: count the source while it is active in either direction.
  if (enabled) sources_[s].enabled = true;
  for (size_t c = 0; c < labels_.size(); ++c) {
    if (labels_[c] != 0)
      Walk(s, static_cast<int64_t>(c), static_cast<Label>(labels_[c]), enabled ? 1 : -1);
  }
  sources_[s].enabled = enabled;
  return absl::OkStatus();
}

absl::Status CSpaceProjection::Check(std::span<const LabelledCell> cells) const {
  const auto n = static_cast<int64_t>(labels_.size());
  for (const LabelledCell& lc : cells) {
    if (lc.cell < 0 || lc.cell >= n) {
      return absl::InvalidArgumentError(
          absl::StrCat("workspace cell ", lc.cell, " outside [0, ", n, ")"));
    }
    if (static_cast<uint8_t>(lc.label) > 2) {
      return absl::InvalidArgumentError(
          absl::StrCat("cell ", lc.cell, ": bad label ", static_cast<int>(lc.label)));
    }
  }
  return absl::OkStatus();
}

absl::Status CSpaceProjection::Rebuild(std::span<const LabelledCell> occupied) {
  if (auto st = Check(occupied); !st.ok()) return st;
  std::fill(labels_.begin(), labels_.end(), 0);
  occupied_ = {0, 0, 0};
  std::fill(obstacle_.count.begin(), obstacle_.count.end(), 0);
  std::fill(human_.count.begin(), human_.count.end(), 0);
  obstacle_.excess.clear();
  human_.excess.clear();
  full_compare_ = true;
  for (const LabelledCell& lc : occupied) SetLabel(lc.cell, lc.label);
  return absl::OkStatus();
}

absl::Status CSpaceProjection::Apply(std::span<const LabelledCell> delta) {
  if (auto st = Check(delta); !st.ok()) return st;
  for (const LabelledCell& lc : delta) SetLabel(lc.cell, lc.label);
  return absl::OkStatus();
}

absl::Status CSpaceProjection::ApplyLabels(std::span<const uint8_t> labels) {
  if (labels.size() != labels_.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("label grid has ", labels.size(), " cells, the LUT grid ", labels_.size()));
  }
  for (size_t c = 0; c < labels.size(); ++c) {
    if (labels[c] > 2) {
      return absl::InvalidArgumentError(absl::StrCat("cell ", c, ": bad label ", int{labels[c]}));
    }
  }
  for (size_t c = 0; c < labels.size(); ++c) {
    if (labels[c] != labels_[c]) SetLabel(static_cast<int64_t>(c), static_cast<Label>(labels[c]));
  }
  return absl::OkStatus();
}

absl::Status CSpaceProjection::SetKeepOut(std::span<const uint32_t> cells) {
  for (size_t i = 0; i < cells.size(); ++i) {
    if (cells[i] >= labels_.size()) {
      return absl::InvalidArgumentError(
          absl::StrCat("keep-out cell ", cells[i], " outside the grid of ", labels_.size()));
    }
  }
  keep_out_.assign(labels_.size(), 0);
  for (uint32_t c : cells) keep_out_[c] = 1;
  for (uint32_t c : cells) SetLabel(c, static_cast<Label>(labels_[c]));
  if (cells.empty()) keep_out_.clear();
  return absl::OkStatus();
}

void CSpaceProjection::SetLabel(int64_t cell, Label label) {
  const auto c = static_cast<size_t>(cell);
  if (label == Label::kFree && KeepOut(cell)) label = Label::kObstacle;
  const auto old = static_cast<Label>(labels_[c]);
  if (old == label) return;
  ++stats_.cells_changed;
  if (old != Label::kFree) {
    for (size_t s = 0; s < sources_.size(); ++s) {
      if (sources_[s].enabled) Walk(s, cell, old, -1);
    }
    --occupied_[static_cast<size_t>(old)];
  }
  labels_[c] = static_cast<uint8_t>(label);
  if (label != Label::kFree) {
    ++occupied_[static_cast<size_t>(label)];
    for (size_t s = 0; s < sources_.size(); ++s) {
      if (sources_[s].enabled) Walk(s, cell, label, +1);
    }
  }
}

bool CSpaceProjection::NeedsCheck(Label k) const {
  // A counter is at most (cells with label k) x (active sources); the caller has counted the
  // cell being walked in occupied_ (it is removed after, added before walking).
  int64_t active = 0;
  for (const Source& s : sources_) active += s.enabled ? 1 : 0;
  return occupied_[static_cast<size_t>(k)] * active > static_cast<int64_t>(kMax);
}

void CSpaceProjection::Walk(size_t s, int64_t cell, Label k, int dir) {
  Counters& ctr = CountersOf(k);
  uint16_t* count = ctr.count.data();
  auto& excess = ctr.excess;
  const bool checked = NeedsCheck(k);
  auto touch = [this](uint32_t c) { Touch(c); };
  int64_t runs = 0, incs = 0;
  const absl::Status st = sources_[s].source->ForEachRun(cell, [&](uint32_t start, uint32_t len) {
    ++runs;
    incs += len;
    if (dir > 0) {
      checked ? Increment<true>(count, excess, start, len, touch)
              : Increment<false>(count, excess, start, len, touch);
    } else {
      checked ? Decrement<true>(count, excess, start, len, touch)
              : Decrement<false>(count, excess, start, len, touch);
    }
  });
  // Every cell walked passed Check() or is a current label: the source cannot refuse it.
  ILOT_CHECK(st.ok(), "CSpaceProjection::Walk: the source refused a checked cell");
  stats_.runs += runs;
  stats_.increments += incs;
}

std::span<const uint32_t> CSpaceProjection::Publish() {
  changed_.clear();
  auto visit = [&](uint32_t c) {
    const uint8_t o = obstacle_.count[c] > 0 ? 1 : 0;
    const uint8_t h = human_.count[c] > 0 ? 1 : 0;
    if (o != obstacle_out_[c] || h != human_out_[c]) {
      obstacle_out_[c] = o;
      human_out_[c] = h;
      changed_.push_back(c);
    }
  };
  if (full_compare_) {
    for (uint32_t c = 0; c < ccells_; ++c) visit(c);
  } else {
    std::sort(touched_.begin(), touched_.end());
    for (uint32_t c : touched_) visit(c);
  }
  for (uint32_t c : touched_) touched_mark_[c] = 0;
  touched_.clear();
  full_compare_ = false;
  last_stats_ = stats_;
  stats_ = {};
  return changed_;
}

absl::StatusOr<uint32_t> CSpaceProjection::Count(const Counters& k, uint32_t c) const {
  if (c >= ccells_) {
    return absl::InvalidArgumentError(
        absl::StrCat("C-cell ", c, " is outside the C-space of ", ccells_, " cells"));
  }
  const auto it = k.excess.find(c);
  return k.count[c] + (it == k.excess.end() ? 0U : it->second);
}

absl::StatusOr<uint32_t> CSpaceProjection::ObstacleCount(uint32_t c) const {
  return Count(obstacle_, c);
}

absl::StatusOr<uint32_t> CSpaceProjection::HumanCount(uint32_t c) const { return Count(human_, c); }

int64_t CSpaceProjection::OccupiedCells(Label label) const {
  return occupied_[static_cast<size_t>(label)];
}

}  // namespace ilot::cspace
