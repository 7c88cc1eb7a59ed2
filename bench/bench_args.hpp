// Shared pieces of the opt-in benchmarks: the "OUT.csv [COUNT] [N...]" command line and the
// process CPU clock.
#pragma once
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

namespace jamfam::bench {

// Process CPU time in seconds (all threads; the benchmarks run one).
inline double cpu() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

struct Args {
  std::string out;      // CSV path
  int count = 0;        // seeds, repeats or families, per benchmark
  std::vector<int> Ns;  // system sizes
};

// Parses "OUT.csv [COUNT] [N...]". COUNT must be >= 1 and each N an even number >= 2; on bad
// input prints the usage line naming `name` and `count_name` and exits with status 2.
inline Args parse_args(int argc, char** argv, const char* name, const char* count_name, int count_default,
                       std::vector<int> Ns_default) {
  auto usage = [&](const std::string& why) {
    std::fprintf(stderr, "%s: %s\nusage: %s OUT.csv [%s >= 1] [N...]\n", name, why.c_str(), name, count_name);
    std::exit(2);
  };
  if (argc < 2) usage("no output file");
  Args a{argv[1], count_default, {}};
  if (argc > 2 && (a.count = std::atoi(argv[2])) < 1)
    usage(std::string(count_name) + " '" + argv[2] + "' is not >= 1");
  for (int k = 3; k < argc; ++k) {
    const int N = std::atoi(argv[k]);
    if (N < 2 || N % 2) usage(std::string("N '") + argv[k] + "' is not an even number >= 2");
    a.Ns.push_back(N);
  }
  if (a.Ns.empty()) a.Ns = std::move(Ns_default);
  return a;
}

}  // namespace jamfam::bench
