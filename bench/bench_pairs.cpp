// Opt-in benchmark: pair search (all pairs x all images, the sheared cell list, and CGAL's
// power triangulation with explicit images) and one FIRE iteration (energy, gradient, step
// over a pair list with skin) versus N, at phi = 0.84 and gamma = 0.3. Medians over repeats.
// Usage: bench_pairs [csv_out]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "jamfam/solvers/fire.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/geometry/power_pairs.hpp"
#include "jamfam/protocols/protocol.hpp"

using namespace jamfam;
using clk = std::chrono::steady_clock;

static double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

int main(int argc, char** argv) {
  std::FILE* out = argc > 1 ? std::fopen(argv[1], "w") : nullptr;
  if (out)
    std::fprintf(out,
                 "N,all_pairs_ms,cell_list_ms,ratio,fire_iteration_us,pairs_listed,cgal_ms,cgal_edges\n");
  std::printf("%5s %14s %14s %8s %18s %10s\n", "N", "all pairs ms", "cell list ms", "ratio",
              "FIRE iteration us", "CGAL ms");
  for (int N : {32, 64, 128, 256, 512, 1024}) {
    auto c = random_configuration<2>(N, 0.3, 0.84, 1);
    const Cell<2> cell = c.cell();
    const double skin = 0.15 * c.a;
    auto rc = [&](int i, int j) { return c.a * 0.5 * (c.shat[i] + c.shat[j]) + skin; };
    std::vector<double> ta, tc, tg;
    std::vector<double> rad;
    for (double sh : c.shat) rad.push_back(0.5 * c.a * sh);
    std::size_t edges = 0;
    for (int r = 0; r < 5; ++r) {
      auto t0 = clk::now();
      auto a = all_image_pairs<2>(cell, c.x, rc);
      ta.push_back(std::chrono::duration<double, std::milli>(clk::now() - t0).count());
      t0 = clk::now();
      auto b = cell_list_pairs<2>(cell, c.x, rc, c.a * 1.4 + skin);
      tc.push_back(std::chrono::duration<double, std::milli>(clk::now() - t0).count());
      if (a.size() != b.size()) std::printf("MISMATCH at N = %d\n", N);
      t0 = clk::now();
      edges = power_triangulation_pairs(cell, c.x, rad).size();
      tg.push_back(std::chrono::duration<double, std::milli>(clk::now() - t0).count());
    }
    // FIRE iterations on the overlapping configuration (pair list rebuilt when stale).
    FireParams fp;
    fp.max_iterations = 2000;
    fp.energy_floor = 0;
    auto cc = c;
    const auto t0 = clk::now();
    auto res = relax(cc, fp, 0.15);
    const double us =
        std::chrono::duration<double, std::micro>(clk::now() - t0).count() / std::max(1L, res.iterations);
    PairList<2> pl;
    pl.build(cell, c.x, c.shat, c.a, skin);
    std::printf("%5d %14.3f %14.3f %8.1f %18.1f %10.3f\n", N, median(ta), median(tc), median(ta) / median(tc),
                us, median(tg));
    if (out)
      std::fprintf(out, "%d,%.4f,%.4f,%.2f,%.2f,%zu,%.4f,%zu\n", N, median(ta), median(tc),
                   median(ta) / median(tc), us, pl.size(), median(tg), edges);
  }
  if (out) std::fclose(out);
  return 0;
}
