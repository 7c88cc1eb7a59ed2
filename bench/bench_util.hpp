// Helpers shared by the benchmarks: CPU time of the calling thread and the median.
#pragma once
#include <algorithm>
#include <cmath>
#include <ctime>
#include <vector>

namespace bench {
// CPU time of this thread in ms (CLOCK_THREAD_CPUTIME_ID: other threads and waiting not counted).
inline double thread_cpu_ms() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}
// The median (mean of the two middle values for an even count); NaN for none.
inline double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
}  // namespace bench
