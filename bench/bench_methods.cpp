// Speed against accuracy of the onset finders (issue 6): CPU time per packing against
// |phi_J - phi_J(exact)|, one curve per method as its tolerance varies.
//
//  - fire-bisection: the paper's rule, FIRE + bisection into [v, 2v]; its estimate is the
//    FIRE packing's phi (no Newton), tolerance v = 1e-8 ... 1e-16.
//  - fire-newton: FIRE + early stop at V/N <= v_fast + Newton on the network (the default,
//    v_fast = 1e-10); tolerance v_fast = 1e-4 ... 1e-12.
//  - ipopt: max a under no-overlap constraints (onset_ipopt.hpp) from the same random start;
//    its estimate is Ipopt's optimum, tolerance = Ipopt tol 1e-4 ... 1e-12.
// Exact: the FIRE methods' reference is protocol 1 with full bisection to [1e-16, 2e-16] and
// Newton to round-off (the fast path agrees with it to 2e-15 when both certify the same
// network); Ipopt's reference is its own optimum polished by Newton (a different packing from
// the same start). A run whose network differs from the reference's, or that fails, is
// recorded with certified = 0 and error = NAN.
//
// usage: bench_methods OUT.csv [SEEDS] [N...]   (default 10 seeds, N = 6 16 32 128)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <string>
#include <vector>

#include "bench_args.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/solvers/onset_ipopt.hpp"
#include "jamfam/protocols/protocol.hpp"

using namespace jamfam;

using bench::cpu;

int main(int argc, char** argv) {
  const auto args = bench::parse_args(argc, argv, "bench_methods", "SEEDS", 10, {6, 16, 32, 128});
  const int seeds = args.count;
  const std::vector<int>& Ns = args.Ns;
  std::ofstream out(args.out);
  out << "method,N,tol,seed,cpu_s,error,certified\n";
  const double gamma = 0.1;
  auto row = [&](const char* m, int N, double tol, int seed, double t, double err, bool ok) {
    char b[200];
    std::snprintf(b, sizeof b, "%s,%d,%g,%d,%.6g,%.6g,%d\n", m, N, tol, seed, t, err, ok ? 1 : 0);
    out << b;
    out.flush();
  };
  for (int N : Ns)
    for (int seed = 0; seed < seeds; ++seed) {
      Protocol1Params ref_p;
      ref_p.finish = Finish::Bisection;
      const auto ref = protocol1<2>(N, gamma, seed, ref_p);
      const std::string ref_key = ref.certified ? network_key(ref.onset.net, ref.onset.cfg.shat, gamma) : "";
      for (double v : {1e-8, 1e-10, 1e-12, 1e-14, 1e-16}) {
        Protocol1Params p;
        p.finish = Finish::Bisection;
        p.v_low = v, p.v_high = 2 * v;
        p.fast_v_max = std::max(p.fast_v_max, p.v_high);  // unused by Bisection, validated
        const double t0 = cpu();
        const auto r = protocol1<2>(N, gamma, seed, p);
        const double t = cpu() - t0;
        const bool same =
            r.certified && ref.certified && network_key(r.onset.net, r.onset.cfg.shat, gamma) == ref_key;
        row("fire-bisection", N, v, seed, t, same ? std::abs(r.phi_fire - ref.onset.phi) : NAN, same);
      }
      for (double v : {1e-4, 1e-6, 1e-8, 1e-10, 1e-12}) {
        Protocol1Params p;
        p.fast_v_max = v;
        const double t0 = cpu();
        const auto r = protocol1<2>(N, gamma, seed, p);
        const double t = cpu() - t0;
        const bool same =
            r.certified && ref.certified && network_key(r.onset.net, r.onset.cfg.shat, gamma) == ref_key;
        row("fire-newton", N, v, seed, t, same ? std::abs(r.onset.phi - ref.onset.phi) : NAN, same);
      }
      const auto start = random_configuration<2>(N, gamma, Protocol1Params{}.phi0, seed);
      for (double tol : {1e-4, 1e-6, 1e-8, 1e-10, 1e-12}) {
        IpoptOnsetParams ip;
        ip.tol = tol;
        const double t0 = cpu();
        const auto r = ipopt_onset<2>(start, ip, NewtonParams{}, CertParams{});
        const double t = cpu() - t0;
        const bool ok = r.status == IpoptOnsetStatus::Certified;
        row("ipopt", N, tol, seed, t, ok ? std::abs(r.phi_ipopt - r.onset.phi) : NAN, ok);
      }
      std::fprintf(stderr, "N = %d seed %d done\n", N, seed);
    }
  return 0;
}
