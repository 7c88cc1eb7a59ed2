// Opt-in benchmark (issue 19): protocol 1 with the scalar pair loop against the AVX2 pair kernel
// (model.hpp PairKernel), side by side in one run: each seed is jammed with both, in alternating
// order (so drift in the machine's speed falls on both), and the two results compared bit for bit
// (phi_J, key, FIRE iterations). Prints median CPU ms per certified packing and the ratio.
// Usage: bench_pair_kernel [seeds=200] [gamma=0.1] [N ...=6 16 32] [csv=PATH]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench_util.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/protocols/protocol.hpp"

using namespace jamfam;

namespace {
using bench::median;
using bench::thread_cpu_ms;
struct Out {
  bool ok;
  double phi;
  long fire;
  std::string key;
};
Out jam(int N, double gamma, int seed, PairKernel k, double& ms) {
  use_pair_kernel(k);
  const double t0 = thread_cpu_ms();
  const auto r = protocol1<2>(N, gamma, static_cast<std::uint64_t>(seed), Protocol1Params{});
  ms = thread_cpu_ms() - t0;
  return {r.certified, r.onset.phi, r.fire_iterations,
          r.certified ? network_key(r.onset.net, r.onset.cfg.shat, r.onset.cfg.gamma) : r.failure};
}
}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args;
  std::string csv;
  for (int a = 1; a < argc; ++a) {
    const std::string s = argv[a];
    if (s.rfind("csv=", 0) == 0)
      csv = s.substr(4);
    else
      args.push_back(s);
  }
  const int seeds = args.size() > 0 ? std::atoi(args[0].c_str()) : 200;
  const double gamma = args.size() > 1 ? std::atof(args[1].c_str()) : 0.1;
  std::vector<int> ns;
  for (std::size_t a = 2; a < args.size(); ++a) ns.push_back(std::atoi(args[a].c_str()));
  if (ns.empty()) ns = {6, 16, 32};
  if (seeds < 1 || std::any_of(ns.begin(), ns.end(), [](int n) { return !is_valid_particle_count(n); })) {
    std::fprintf(stderr, "usage: bench_pair_kernel [seeds >= 1] [gamma] [N (even, >= 2) ...] [csv=PATH]\n");
    return 2;
  }
  if (!pair_kernel_available(PairKernel::Avx2)) {
    std::fprintf(stderr, "bench_pair_kernel: this CPU has no AVX2\n");
    return 2;
  }
  std::FILE* out = csv.empty() ? nullptr : std::fopen(csv.c_str(), "w");
  if (!csv.empty() && !out) {
    std::fprintf(stderr, "bench_pair_kernel: cannot write '%s'\n", csv.c_str());
    return 4;
  }
  if (out)
    std::fprintf(out, "N,gamma,seeds,certified_both,same_bits,median_cpu_ms_scalar,median_cpu_ms_avx2\n");
  std::printf("%4s %6s %12s %12s %7s %10s %10s\n", "N", "seeds", "scalar ms", "avx2 ms", "ratio", "same bits",
              "certified");
  for (int N : ns) {
    std::vector<double> ms[2];
    int same = 0, ok = 0;
    for (int s = 0; s < seeds; ++s) {
      Out o[2];
      double t[2];
      const int first = s % 2;  // alternate which kernel runs first
      for (int r = 0; r < 2; ++r) {
        const int k = (first + r) % 2;
        o[k] = jam(N, gamma, s, k == 0 ? PairKernel::Scalar : PairKernel::Avx2, t[k]);
      }
      same += o[0].ok == o[1].ok && o[0].key == o[1].key && o[0].fire == o[1].fire &&
              std::memcmp(&o[0].phi, &o[1].phi, sizeof(double)) == 0;
      if (o[0].ok && o[1].ok) {
        ++ok;
        ms[0].push_back(t[0]), ms[1].push_back(t[1]);
      }
    }
    const double a = median(ms[0]), b = median(ms[1]);
    std::printf("%4d %6d %12.3f %12.3f %6.2fx %5d/%-4d %5d/%-4d\n", N, seeds, a, b, a / b, same, seeds, ok,
                seeds);
    if (out) std::fprintf(out, "%d,%.10g,%d,%d,%d,%.4f,%.4f\n", N, gamma, seeds, ok, same, a, b);
  }
  if (out) std::fclose(out);
  return 0;
}
