// Run-time checks of preconditions that only a bug of the caller can break, on paths too hot
// for a Status (a grid index inside a search loop). A failed check prints what failed and where,
// then aborts: a clear error at the fault, never undefined behaviour further on. Input from
// outside (RPCs, files, flags, options) is validated with a Status instead, never with this.
//
//   ILOT_CHECK(cell >= 0 && cell < Cells(), "GridTopology::Coords: cell outside the grid");
#pragma once
#include <cstdio>
#include <cstdlib>

namespace ilot::util {

[[noreturn]] inline void CheckFailed(const char* condition, const char* what, const char* file,
                                     int line) {
  std::fprintf(stderr, "%s:%d: precondition failed: %s (%s)\n", file, line, what, condition);
  std::fflush(stderr);
  std::abort();
}

}  // namespace ilot::util

#define ILOT_CHECK(condition, what)                                    \
  do {                                                                 \
    if (!(condition)) [[unlikely]]                                     \
      ::ilot::util::CheckFailed(#condition, what, __FILE__, __LINE__); \
  } while (0)
