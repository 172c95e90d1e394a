#include "ilot/util/progress.h"

#include <unistd.h>

#include <cstdio>

#include "absl/strings/str_format.h"

namespace ilot::util {

Progress::Progress(uint64_t total, const Clock& clock)
    : total_(total), clock_(clock), start_ns_(clock.MonotonicNs()) {}

double Progress::Fraction() const {
  const uint64_t t = total();
  return t == 0 ? 0.0 : static_cast<double>(done()) / static_cast<double>(t);
}

double Progress::ElapsedSeconds() const {
  return static_cast<double>(clock_.MonotonicNs() - start_ns_) * 1e-9;
}

double Progress::RatePerSecond() const {
  const double s = ElapsedSeconds();
  return s > 0 ? static_cast<double>(done()) / s : 0.0;
}

double Progress::EtaSeconds() const {
  const double rate = RatePerSecond();
  if (rate <= 0 || total() == 0) return -1;
  return static_cast<double>(total() - std::min(done(), total())) / rate;
}

std::string FormatDuration(double s) {
  if (s < 0) return "?";
  if (s < 60) return absl::StrFormat("%.1f s", s);
  if (s < 3600)
    return absl::StrFormat("%d min %02d s", static_cast<int>(s) / 60, static_cast<int>(s) % 60);
  return absl::StrFormat("%d h %02d min", static_cast<int>(s) / 3600,
                         (static_cast<int>(s) / 60) % 60);
}

ProgressBar::ProgressBar(const Progress& progress, std::string label, bool force,
                         std::chrono::milliseconds period)
    : progress_(progress), label_(std::move(label)), tty_(force || ::isatty(STDERR_FILENO) != 0) {
  // On a terminal: redraw in place. Elsewhere (logs, CI): one line every 5 s.
  const auto step = tty_ ? period : std::chrono::milliseconds(5000);
  const int64_t step_ns = std::chrono::nanoseconds(step).count();
  thread_ = std::jthread([this, step_ns](std::stop_token stop) {
    const Clock& clock = progress_.clock();
    for (int64_t next = clock.MonotonicNs() + step_ns; clock.SleepUntil(next, stop);
         next += step_ns) {
      Draw(false);
    }
  });
}

ProgressBar::~ProgressBar() {
  thread_.request_stop();
  if (thread_.joinable()) thread_.join();
  Draw(true);
}

void ProgressBar::Draw(bool final_line) const {
  const double f = progress_.Fraction();
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(f * kWidth);
  std::string bar(static_cast<size_t>(filled), '#');
  bar.resize(kWidth, '.');
  const std::string line = absl::StrFormat(
      "%s [%s] %5.1f%%  %llu/%llu  %.0f/s  elapsed %s  eta %s", label_, bar, 100.0 * f,
      static_cast<unsigned long long>(progress_.done()),
      static_cast<unsigned long long>(progress_.total()), progress_.RatePerSecond(),
      FormatDuration(progress_.ElapsedSeconds()), FormatDuration(progress_.EtaSeconds()));
  if (tty_) {
    std::fprintf(stderr, "\r%s\033[K%s", line.c_str(), final_line ? "\n" : "");
  } else {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
  std::fflush(stderr);
}

}  // namespace ilot::util
