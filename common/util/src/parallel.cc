#include "ilot/util/parallel.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <thread>

namespace ilot::util {
namespace {

// The job lives in a shared_ptr so that a late helper may still look at the counters after the
// caller has returned; fn is only called for claimed units, i.e. before the caller returns.
struct Job {
  const std::function<void(std::int64_t)>* fn = nullptr;
  std::int64_t units = 0;
  std::atomic<std::int64_t> next{0};
  std::atomic<std::int64_t> done{0};
};

void Work(Job& job) {
  for (std::int64_t u; (u = job.next.fetch_add(1, std::memory_order_relaxed)) < job.units;) {
    (*job.fn)(u);
    job.done.fetch_add(1, std::memory_order_acq_rel);
  }
}

// Helpers are started on first use and kept (never destroyed: no static destruction order
// issue at exit). Each posting queues one ticket per wanted helper.
class HelperPool {
 public:
  static HelperPool& Get() {
    static auto* pool = new HelperPool();
    return *pool;
  }
  void Post(int helpers, const std::function<void()>& work) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      while (static_cast<int>(workers_) < helpers) {
        std::thread([this] { Loop(); }).detach();
        ++workers_;
      }
      for (int i = 0; i < helpers; ++i) tickets_.push_back(work);
    }
    if (helpers == 1) {
      cv_.notify_one();
    } else {
      cv_.notify_all();
    }
  }

 private:
  void Loop() {
    while (true) {
      std::function<void()> work;
      {
        std::unique_lock<std::mutex> lock(mu_);
        cv_.wait(lock, [this] { return !tickets_.empty(); });
        work = std::move(tickets_.front());
        tickets_.pop_front();
      }
      work();
    }
  }
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> tickets_;
  std::size_t workers_ = 0;
};

}  // namespace

void PostToHelpers(int helpers, std::function<void()> work) {
  if (helpers > 0) HelperPool::Get().Post(helpers, work);
}

void ParallelFor(std::int64_t units, int threads, const std::function<void(std::int64_t)>& fn) {
  if (threads <= 0) threads = static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));
  const int helpers =
      static_cast<int>(std::min<std::int64_t>(std::min(threads, 64) - 1, units - 1));
  if (helpers <= 0) {
    for (std::int64_t u = 0; u < units; ++u) fn(u);
    return;
  }
  auto job = std::make_shared<Job>();
  job->fn = &fn;
  job->units = units;
  PostToHelpers(helpers, [job] { Work(*job); });
  Work(*job);
  for (int spin = 0; job->done.load(std::memory_order_acquire) < units; ++spin) {
    if (spin > 64) std::this_thread::yield();
  }
}

}  // namespace ilot::util
