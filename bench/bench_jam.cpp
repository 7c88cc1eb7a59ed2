// Opt-in benchmark of the core operation (issue 2): one certified packing by protocol 1.
// For N = 6, 16, 32 disks (dim 2) or N = 16, 32, 64 spheres (dim 3; issue 7's N = 64 target)
// at gamma = 0.1, both finishes (fast: early Newton; bisection: to the 1e-16 window, then
// Newton): median CPU time per certified packing (thread CPU clock), median FIRE iterations
// and minimisations, certified fraction, and |phi_J(bisection) - phi_J(fast)| over seeds
// certified both ways.
// Usage: bench_jam [seeds_per_N=200] [csv_out] [dim=2]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <string>
#include <vector>

#include "bench_util.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/protocols/protocol.hpp"

using namespace jamfam;

namespace {
using bench::median;
using bench::thread_cpu_ms;
struct Run {
  bool ok;
  double ms, phi;
  long fire, mins;
  std::string key, failure;
};

template <int D>
void run_all(int seeds, std::FILE* out) {
  for (int N : D == 2 ? std::vector<int>{6, 16, 32} : std::vector<int>{16, 32, 64}) {
    std::vector<Run> runs[2];
    for (int f = 0; f < 2; ++f) {
      Protocol1Params p;
      p.finish = f == 0 ? Finish::Fast : Finish::Bisection;
      for (int s = 0; s < seeds; ++s) {
        const double t0 = thread_cpu_ms();
        auto r = protocol1<D>(N, 0.1, s, p);
        const double ms = thread_cpu_ms() - t0;
        runs[f].push_back({r.certified, ms, r.onset.phi, r.fire_iterations, r.minimisations,
                           r.certified ? network_key(r.onset.net, r.onset.cfg.shat, r.onset.cfg.gamma) : "",
                           r.failure});
      }
    }
    std::vector<double> dphi;
    int mismatches = 0;
    for (int s = 0; s < seeds; ++s)
      if (runs[0][s].ok && runs[1][s].ok) {
        dphi.push_back(std::abs(runs[0][s].phi - runs[1][s].phi));
        mismatches += runs[0][s].key != runs[1][s].key;
      }
    const double dmax = dphi.empty() ? NAN : *std::max_element(dphi.begin(), dphi.end());
    for (int f = 0; f < 2; ++f) {
      std::vector<double> ms, fire, mins;
      int ok = 0;
      for (const auto& r : runs[f]) {
        if (!r.ok) continue;
        ++ok;
        ms.push_back(r.ms);
        fire.push_back(static_cast<double>(r.fire));
        mins.push_back(static_cast<double>(r.mins));
      }
      const char* name = f == 0 ? "fast" : "bisection";
      std::printf("%4d %-9s %6d %8.1f%% %14.2f %12.0f %10.0f %14.2e %14.2e\n", N, name, seeds,
                  100.0 * ok / seeds, median(ms), median(fire), median(mins), dmax, median(dphi));
      if (out)
        std::fprintf(out, "%d,%d,%s,%d,%d,%.4f,%.0f,%.0f,%.3e,%.3e,%d\n", D, N, name, seeds, ok, median(ms),
                     median(fire), median(mins), dmax, median(dphi), mismatches);
      for (std::size_t s = 0; s < runs[f].size(); ++s)
        if (!runs[f][s].ok)
          std::printf("     N=%d %s seed %zu failed: %s\n", N, name, s, runs[f][s].failure.c_str());
    }
    if (mismatches) std::printf("     N=%d: %d seeds with different keys fast vs bisection\n", N, mismatches);
  }
}
}  // namespace

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 200;
  const std::string csv = argc > 2 ? argv[2] : "";
  const int dim = argc > 3 ? std::atoi(argv[3]) : 2;
  if (seeds < 1 || (dim != 2 && dim != 3)) {
    std::fprintf(stderr, "usage: bench_jam [seeds_per_N >= 1] [csv_out] [dim 2|3]\n");
    return 2;
  }
  std::FILE* out = csv.empty() ? nullptr : std::fopen(csv.c_str(), "w");
  if (!csv.empty() && !out) {
    std::fprintf(stderr, "bench_jam: cannot write '%s'\n", csv.c_str());
    return 4;
  }
  if (out)
    std::fprintf(out,
                 "dim,N,finish,seeds,certified,median_cpu_ms,median_fire_iterations,median_minimisations,"
                 "max_abs_dphi_fast_vs_bisection,median_abs_dphi,key_mismatches\n");
  std::printf("%4s %-9s %6s %9s %14s %12s %10s %14s %14s\n", "N", "finish", "seeds", "certified",
              "median CPU ms", "median FIRE", "median min", "max|dphi_J|", "median|dphi_J|");
  if (dim == 2)
    run_all<2>(seeds, out);
  else
    run_all<3>(seeds, out);
  if (out) std::fclose(out);
  return 0;
}
