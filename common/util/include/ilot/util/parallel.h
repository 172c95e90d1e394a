// Work sharing on a process-wide pool of helper threads.
//   ilot::util::ParallelFor(8, 2, [&](int64_t unit) { Process(shard[unit]); });
// Units are claimed with an atomic counter by the caller and by up to threads - 1 helpers, so a
// helper that starts late (the machine is busy) finds nothing left and the caller never waits
// for a thread that has not claimed work, only for claimed units: a loaded machine degrades to
// fewer threads, never to a stall. fn must be safe to call concurrently for distinct units.
#pragma once
#include <cstdint>
#include <functional>

namespace ilot::util {

/// Runs fn(u) once for every u in [0, units) on the caller and up to threads - 1 helpers
/// (threads <= 0: std::thread::hardware_concurrency()); returns when all calls returned.
void ParallelFor(std::int64_t units, int threads, const std::function<void(std::int64_t)>& fn);

/// The pool under ParallelFor, for schedulers of their own (claimed units, phases): runs `work`
/// on `helpers` pool threads (started on first use, never stopped), returns at once. `work`
/// must own what it touches (a shared_ptr to the job) and only take units nobody claimed, so
/// that a helper starting after the caller finished does nothing harmful.
void PostToHelpers(int helpers, std::function<void()> work);

}  // namespace ilot::util
