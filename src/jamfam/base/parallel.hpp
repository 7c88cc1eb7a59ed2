// Ordered parallel map over an index range (the one thread pool of jamfam).
#pragma once
#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "jamfam/base/errors.hpp"

namespace jamfam {

// The most work items ((gamma, seed) pairs) one run of enumerate or ensemble lists in memory:
// 1e7 (~160 MB at 16 bytes each) covers 1e5 seeds x 100 gamma values; larger jobs are split
// into shards (--shard k/K) or consecutive seed ranges, which resume and merge exactly.
inline constexpr double kMaxRunItems = 1e7;

// Run work(k) -> T for k in [0, count) on `threads` threads; emit(k, T&&) is called on the
// calling thread in order of k (so output does not depend on the thread count) as soon as
// results are ready. Results are typed values (never text to be parsed back). Work is handed
// out in chunks so memory stays bounded whatever the count. An exception from work stops the
// run and is rethrown after the threads join, and so is one from emit (the workers finish
// their current item and stop); failing to start a thread throws IoError.
template <class Work, class Emit>
void run_ordered(long count, int threads, Work&& work, Emit&& emit) {
  using T = std::decay_t<std::invoke_result_t<Work&, long>>;
  const long chunk = std::max<long>(1024, 64L * threads);
  for (long base = 0; base < count; base += chunk) {
    const long n = std::min(chunk, count - base);
    std::vector<std::optional<T>> done(n);
    std::mutex mu;
    std::condition_variable cv;
    std::atomic<long> next{0};
    std::exception_ptr error;
    auto worker = [&] {
      for (;;) {
        const long k = next++;
        if (k >= n) return;
        std::optional<T> r;
        try {
          r.emplace(work(base + k));
        } catch (...) {
          std::lock_guard<std::mutex> lock(mu);
          if (!error) error = std::current_exception();
          next = n;
          cv.notify_all();
          return;
        }
        std::lock_guard<std::mutex> lock(mu);
        done[k] = std::move(r);
        cv.notify_all();
      }
    };
    std::vector<std::thread> pool;
    const int nt = static_cast<int>(std::min<long>(threads, n));
    try {
      for (int t = 0; t < nt; ++t) pool.emplace_back(worker);
    } catch (...) {  // could not start a thread: stop the started ones cleanly
      next = n;
      for (auto& t : pool) t.join();
      throw IoError("cannot start " + std::to_string(nt) + " threads");
    }
    for (long k = 0; k < n; ++k) {
      std::unique_lock<std::mutex> lock(mu);
      cv.wait(lock, [&] { return done[k].has_value() || error; });
      if (error) break;
      T r = std::move(*done[k]);
      done[k].reset();
      lock.unlock();
      try {
        emit(base + k, std::move(r));
      } catch (...) {  // e.g. a write error: stop the workers, join them, then report it
        next = n;
        for (auto& t : pool) t.join();
        throw;
      }
    }
    for (auto& t : pool) t.join();
    if (error) std::rethrow_exception(error);
  }
}

}  // namespace jamfam
