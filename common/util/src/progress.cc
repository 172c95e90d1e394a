#include "ilot/util/progress.h"

#include <unistd.h>

#include <cstdio>

#include "absl/strings/str_format.h"

namespace ilot::util {

Progress::Progress(uint64_t total) : total_(total), start_(std::chrono::steady_clock::now()) {}

double Progress::Fraction() const {
  const uint64_t t = total();
  return t == 0 ? 0.0 : static_cast<double>(done()) / static_cast<double>(t);
}

double Progress::ElapsedSeconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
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
  thread_ = std::thread([this, step] {
    auto next = std::chrono::steady_clock::now() + step;
    while (!stop_.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (std::chrono::steady_clock::now() < next) continue;
      next += step;
      Draw(false);
    }
  });
}

ProgressBar::~ProgressBar() {
  stop_.store(true);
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
