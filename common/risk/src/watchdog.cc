#include "ilot/risk/watchdog.h"

#include <limits>

#include "absl/strings/str_cat.h"

namespace ilot::risk {

absl::StatusOr<int> Watchdogs::Add(std::string name, int64_t deadline_ns) {
  if (name.empty()) return absl::InvalidArgumentError("watchdog input: empty name");
  if (Find(name) >= 0) return absl::InvalidArgumentError(absl::StrCat(name, ": duplicate input"));
  if (deadline_ns <= 0) {
    return absl::InvalidArgumentError(absl::StrCat(name, ": deadline must be > 0"));
  }
  inputs_.push_back({std::move(name), deadline_ns, std::nullopt});
  return size() - 1;
}

absl::Status Watchdogs::Feed(int i, int64_t source_ns, int64_t now_ns) {
  if (i < 0 || i >= size())
    return absl::InvalidArgumentError(absl::StrCat("input ", i, ": unknown"));
  Input& in = inputs_[static_cast<std::size_t>(i)];
  if (source_ns > now_ns && source_ns - now_ns > kMaxFutureNs) {
    return absl::InvalidArgumentError(absl::StrCat(in.name, ": source time ", source_ns, " ns is ",
                                                   (source_ns - now_ns) / 1'000'000,
                                                   " ms in the future"));
  }
  if (!in.newest_ns || source_ns > *in.newest_ns) in.newest_ns = source_ns;
  return absl::OkStatus();
}

int64_t Watchdogs::Age(int i, int64_t now_ns) const {
  const Input& in = inputs_[static_cast<std::size_t>(i)];
  if (!in.newest_ns) return std::numeric_limits<int64_t>::max();
  return now_ns > *in.newest_ns ? now_ns - *in.newest_ns : 0;
}

bool Watchdogs::Stale(int i, int64_t now_ns) const {
  return Age(i, now_ns) > inputs_[static_cast<std::size_t>(i)].deadline_ns;
}

std::optional<int> Watchdogs::FirstStale(int64_t now_ns, int skip) const {
  for (int i = 0; i < size(); ++i) {
    if (i != skip && Stale(i, now_ns)) return i;
  }
  return std::nullopt;
}

int Watchdogs::Find(std::string_view name) const {
  for (int i = 0; i < size(); ++i) {
    if (inputs_[static_cast<std::size_t>(i)].name == name) return i;
  }
  return -1;
}

}  // namespace ilot::risk
