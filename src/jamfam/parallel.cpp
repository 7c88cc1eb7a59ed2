#include "jamfam/parallel.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "jamfam/errors.hpp"

namespace jamfam {

void run_ordered(long count, int threads, const std::function<std::string(long)>& work,
                 const std::function<void(long, const std::string&)>& emit) {
  const long chunk = std::max<long>(1024, 64L * threads);
  for (long base = 0; base < count; base += chunk) {
    const long n = std::min(chunk, count - base);
    std::vector<std::optional<std::string>> done(n);
    std::mutex mu;
    std::condition_variable cv;
    std::atomic<long> next{0};
    std::exception_ptr error;
    auto worker = [&] {
      for (;;) {
        const long k = next++;
        if (k >= n) return;
        std::string r;
        try {
          r = work(base + k);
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
      std::string r = std::move(*done[k]);
      done[k].reset();
      lock.unlock();
      emit(base + k, r);
    }
    for (auto& t : pool) t.join();
    if (error) std::rethrow_exception(error);
  }
}

}  // namespace jamfam
