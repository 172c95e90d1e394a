// Allocator settings for processes that allocate and free megabyte buffers at sensor rate (a
// 640x480 float depth image is 1.2 MB; ilot-sim renders two at 15 Hz, perception parses them).
// glibc serves such blocks with mmap and returns them with munmap, or trims freed heap, so every
// frame page-faults its buffers in again: measured on ilot-bench sim baxter-table, 41k page
// faults and half of the step time. Called once at the start of main(), before any thread.
//   ilot::util::KeepLargeBuffers();
#pragma once
#include <malloc.h>

namespace ilot::util {

/// Serves blocks below 32 MiB from the heap and keeps up to 128 MiB of freed heap: buffers are
/// reused instead of faulted in again. Returns false if glibc refused a setting.
inline bool KeepLargeBuffers() {
  const bool mmap_ok = mallopt(M_MMAP_THRESHOLD, 32 << 20) == 1;
  const bool trim_ok = mallopt(M_TRIM_THRESHOLD, 128 << 20) == 1;
  return mmap_ok && trim_ok;
}

}  // namespace ilot::util
