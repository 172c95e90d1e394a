// Progress of long work: a thread-safe counter plus rate/ETA, and a terminal progress bar.
//   ilot::util::Progress p(total); ... p.Add(n); ...
//   ilot::util::ProgressBar bar(p, "LUT");  // redraws on stderr from its own thread until
//   destroyed
#pragma once
#include <atomic>
#include <chrono>
#include <cstdint>
#include <stop_token>
#include <string>
#include <thread>

#include "ilot/util/clock.h"

namespace ilot::util {

class Progress {
 public:
  /// Elapsed time, rate and ETA come from `clock` (not owned; it must outlive this).
  explicit Progress(uint64_t total = 0, const Clock& clock = RealClock::Instance());
  void SetTotal(uint64_t total) { total_.store(total); }
  void Add(uint64_t n) { done_.fetch_add(n, std::memory_order_relaxed); }
  [[nodiscard]] uint64_t done() const { return done_.load(std::memory_order_relaxed); }
  [[nodiscard]] uint64_t total() const { return total_.load(); }
  [[nodiscard]] double Fraction() const;
  [[nodiscard]] double ElapsedSeconds() const;
  [[nodiscard]] double RatePerSecond() const;
  [[nodiscard]] double EtaSeconds() const;  ///< < 0 while unknown
  [[nodiscard]] const Clock& clock() const { return clock_; }

 private:
  std::atomic<uint64_t> total_;
  std::atomic<uint64_t> done_{0};
  const Clock& clock_;
  int64_t start_ns_;
};

class ProgressBar {
 public:
  /// Draws on stderr every `period` (of progress.clock()) while alive when stderr is a terminal
  /// (or `force`), else prints a plain line every 5 s.
  ProgressBar(const Progress& progress, std::string label, bool force = false,
              std::chrono::milliseconds period = std::chrono::milliseconds(200));
  ~ProgressBar();  ///< draws the final state and a newline
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

 private:
  void Draw(bool final_line) const;
  const Progress& progress_;
  std::string label_;
  bool tty_;
  std::jthread thread_;  // destruction requests its stop and joins
};

/// "1 h 02 min", "3.2 s" …
std::string FormatDuration(double seconds);

}  // namespace ilot::util
