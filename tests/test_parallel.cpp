// run_ordered (base/parallel.hpp): emits in index order whatever the thread count, and an
// exception from a worker or from emit reaches the caller after the threads join (before
// the fix, one from emit left joinable threads behind: std::terminate, exit 134).
#include <catch2/catch.hpp>
#include <stdexcept>
#include <vector>

#include "jamfam/base/parallel.hpp"

using namespace jamfam;

TEST_CASE("run_ordered emits every index in order for 1, 2 and 5 threads across chunks", "[parallel]") {
  for (int threads : {1, 2, 5}) {
    std::vector<long> got;
    const long count = 3000;  // > one chunk of 1024
    run_ordered(
        count, threads, [](long k) { return 3 * k + 1; },
        [&](long k, long v) {
          REQUIRE(v == 3 * k + 1);
          got.push_back(k);
        });
    REQUIRE(got.size() == static_cast<std::size_t>(count));
    for (long k = 0; k < count; ++k) REQUIRE(got[k] == k);
  }
}

TEST_CASE("run_ordered rethrows an exception from emit or from work after joining", "[parallel]") {
  for (int threads : {1, 4}) {
    long emitted = 0;
    REQUIRE_THROWS_AS(run_ordered(
                          200, threads, [](long k) { return k; },
                          [&](long k, long) {
                            if (k == 7) throw std::runtime_error("write failed");
                            ++emitted;
                          }),
                      std::runtime_error);
    REQUIRE(emitted == 7);
    REQUIRE_THROWS_AS(run_ordered(
                          200, threads,
                          [](long k) {
                            if (k == 11) throw std::logic_error("bad seed");
                            return k;
                          },
                          [](long, long) {}),
                      std::logic_error);
  }
}
