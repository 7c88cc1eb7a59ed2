// Speed against accuracy of the family tracer (issue 6, chart 2): max error of phi(gamma)
// over a family against the CPU time to get it,
//  - continuation with max_step = 0.1 ... 1e-3 (cubic Hermite between the points), and
//  - the paper's way: protocol 1 on a gamma grid of step dg, the family read by linear
//    interpolation between grid packings; its cost counted as (span/dg) x the median CPU time
//    of one protocol-1 packing (a lower bound: as if every seed landed on this family), its
//    error as the interpolation error plus the FIRE-window error of each grid packing
//    (measured: the 1e-16 window leaves phi 2e-8 above the onset, bench_methods).
// Reference: the same family traced with max_step 1e-4, every point Newton-exact.
//
// usage: bench_tracer OUT.csv [FAMILIES] [N...]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <vector>

#include "bench_args.hpp"
#include "jamfam/protocols/protocol.hpp"
#include "trace.hpp"

using namespace jamfam;

using bench::cpu;

int main(int argc, char** argv) {
  const auto args = bench::parse_args(argc, argv, "bench_tracer", "FAMILIES", 8, {6, 16});
  const int fams = args.count;
  const std::vector<int>& Ns = args.Ns;
  std::ofstream out(args.out);
  out << "method,N,step,family,cpu_s,max_error,span,end_error\n";
  for (int N : Ns) {
    int done = 0;
    std::vector<double> t_p1;
    std::vector<std::pair<double, double>> seen;  // (gamma_min, phi_min): one row per family, not per seed
    for (std::uint64_t seed = 0; done < fams && seed < 200; ++seed) {
      const double t0 = cpu();
      const auto r = protocol1<2>(N, 0.2, seed, Protocol1Params{});
      t_p1.push_back(cpu() - t0);
      if (!r.certified) continue;
      ContinuationParams fine;
      fine.max_step = 1e-4, fine.initial_step = 1e-4, fine.store_stride = 1;
      const auto ref = trace_family<2>(r.onset.cfg, fine);
      if (ref.points.size() < 20) continue;
      bool dup = false;
      for (const auto& [g, ph] : seen)
        dup = dup || (std::abs(g - ref.gamma_min) < 1e-9 && std::abs(ph - ref.phi_min) < 1e-9);
      if (dup) continue;
      seen.push_back({ref.gamma_min, ref.phi_min});
      const double span = ref.gamma_max - ref.gamma_min;
      auto max_err = [&](auto&& phi_at) {
        double e = 0;
        for (const auto& q : ref.points) e = std::max(e, std::abs(phi_at(q.gamma) - q.phi));
        return e;
      };
      for (double step : {0.1, 0.03, 0.01, 0.003, 0.001}) {
        ContinuationParams cp;
        cp.max_step = step, cp.initial_step = std::min(cp.initial_step, step);
        const double t0 = cpu();
        const auto f = trace_family<2>(r.onset.cfg, cp);
        const double t = cpu() - t0;
        const double e = max_err([&](double g) {
          const double v = family_phi_at(f, g);
          return std::isnan(v) ? 1.0 : v;  // outside the coarse family: counts as a miss
        });
        char b[200];
        const double ee =
            std::max(std::abs(f.gamma_min - ref.gamma_min), std::abs(f.gamma_max - ref.gamma_max));
        std::snprintf(b, sizeof b, "continuation,%d,%g,%d,%.6g,%.6g,%.6g,%.3g\n", N, step, done, t, e, span,
                      ee);
        out << b;
      }
      std::vector<double> sorted = t_p1;
      std::sort(sorted.begin(), sorted.end());
      const double tp = sorted[sorted.size() / 2];
      for (double dg : {0.01, 0.003, 0.001}) {
        // Linear interpolation between the exact values at the grid gammas inside the family.
        std::vector<std::pair<double, double>> grid;
        for (double g = std::ceil(ref.gamma_min / dg) * dg; g <= ref.gamma_max; g += dg)
          grid.push_back({g, family_phi_at(ref, g)});
        if (grid.size() < 2) continue;
        // Inside the sampled range only; the ends are known to within a grid step (end_error).
        const double e = max_err([&](double g) {
          if (g < grid.front().first || g > grid.back().first) return family_phi_at(ref, g);
          std::size_t k = 1;
          while (k + 1 < grid.size() && grid[k].first < g) ++k;
          const auto [g0, p0] = grid[k - 1];
          const auto [g1, p1] = grid[k];
          return p0 + (p1 - p0) * (g - g0) / (g1 - g0) + 2e-8;
        });
        char b[200];
        const double ee = std::max(grid.front().first - ref.gamma_min, ref.gamma_max - grid.back().first);
        std::snprintf(b, sizeof b, "grid,%d,%g,%d,%.6g,%.6g,%.6g,%.3g\n", N, dg, done, tp * grid.size(), e,
                      span, ee);
        out << b;
      }
      ++done;
      std::fprintf(stderr, "N = %d family %d (span %.3f)\n", N, done, span);
    }
  }
  return 0;
}
