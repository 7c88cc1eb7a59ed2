// The contact threshold when reading a network off a FIRE packing (issue 6 stability suite):
// fraction of right networks against the threshold and against V/N at the stop.
// For each seed, the reference is protocol 1 bisected into [1e-16, 2e-16] + Newton (certified);
// the FIRE packing at window [v, 2v] is read with threshold thr (a pair is a contact when its
// gap r/sigma - 1 < thr) and is right when Newton + certificate give the reference's network
// (same key) and phi_J to 1e-12.
//
// usage: bench_threshold OUT.csv [SEEDS] [N...]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <vector>

#include "bench_args.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/protocols/protocol.hpp"

using namespace jamfam;

int main(int argc, char** argv) {
  const auto args = bench::parse_args(argc, argv, "bench_threshold", "SEEDS", 20, {16, 32});
  const int seeds = args.count;
  const std::vector<int>& Ns = args.Ns;
  const std::vector<double> windows{1e-16, 1e-14, 1e-12, 1e-10, 1e-8, 1e-6};
  const std::vector<double> thresholds{-1e-5, -1e-7, -1e-9, -1e-11, -1e-13, 0.0, 1e-9, 1e-6, 1e-3};
  std::ofstream out(args.out);
  out << "N,v_window,threshold,right,runs\n";
  const double gamma = 0.1;
  for (int N : Ns) {
    std::map<std::pair<double, double>, std::pair<int, int>> tally;
    for (int seed = 0; seed < seeds; ++seed) {
      Protocol1Params rp;
      rp.finish = Finish::Bisection;
      const auto ref = protocol1<2>(N, gamma, seed, rp);
      if (!ref.certified) continue;
      const std::string key = network_key(ref.onset.net, ref.onset.cfg.shat, gamma);
      for (double v : windows) {
        Protocol1Params p = rp;
        p.v_low = v, p.v_high = 2 * v, p.fast_v_max = std::max(p.fast_v_max, 2 * v);
        const auto r = protocol1<2>(N, gamma, seed, p);
        if (r.fire_packing.x.empty()) continue;
        for (double thr : thresholds) {
          // As protocol 1 does: Newton on the network read, rattlers placed, re-certified.
          auto on = exact_onset(r.fire_packing, ContactParams{thr}, NewtonParams{}, CertParams{});
          if (on.newton.status == NewtonStatus::Converged) {
            Configuration<2> c = on.cfg;
            if (settle_rattlers(c, on.net, FireParams{}, 0.15))
              on = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
          }
          const bool right = on.cert.certified && std::abs(on.phi - ref.onset.phi) < 1e-12 &&
                             network_key(on.net, on.cfg.shat, gamma) == key;
          auto& t = tally[{v, thr}];
          t.first += right, ++t.second;
        }
      }
      std::fprintf(stderr, "N = %d seed %d\n", N, seed);
    }
    for (const auto& [k, t] : tally) {
      char b[160];
      std::snprintf(b, sizeof b, "%d,%g,%g,%d,%d\n", N, k.first, k.second, t.first, t.second);
      out << b;
    }
  }
  return 0;
}
