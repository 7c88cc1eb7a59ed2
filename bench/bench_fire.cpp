// FIRE cost per iteration against LAMMPS' FIRE on the same configuration and potential
// (issue 5 target: >= 2x faster at N = 512). Writes the configuration as a LAMMPS data
// file, the harmonic pair law as a fine `pair_style table` and an input script running
// LAMMPS' `min_style fire` for the same number of iterations with the same time step;
// then times jamfam's FIRE (tolerances off, so it runs exactly `iterations` steps).
// bench/bench_lammps.sh runs both and prints the ratio.
//
// usage: bench_fire N PHI ITERATIONS REPEATS OUTDIR
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "jamfam/fire.hpp"
#include "jamfam/model.hpp"
#include "jamfam/protocol.hpp"

using namespace jamfam;

int main(int argc, char** argv) {
  if (argc != 6) {
    std::fprintf(stderr, "usage: bench_fire N PHI ITERATIONS REPEATS OUTDIR\n");
    return 2;
  }
  const int N = std::atoi(argv[1]);
  const double phi = std::atof(argv[2]);
  const long iters = std::atol(argv[3]);
  const int reps = std::atoi(argv[4]);
  const std::filesystem::path out(argv[5]);
  std::filesystem::create_directories(out);
  auto cfg = random_configuration<2>(N, 0.0, 0.4, 1);
  cfg.a = scale_for_phi(2, cfg.shat, phi, cfg.L);
  {  // A common start without near-coincident disks (LAMMPS' table has an inner cutoff).
    FireParams pre;
    pre.max_iterations = 300;
    relax(cfg, pre, 0.15);
  }
  const double sS = cfg.a, sL = 1.4 * cfg.a;

  // LAMMPS data file: type 1 small, type 2 large, 2D box [0, 1)^2 with a thin z.
  {
    std::ofstream d(out / "data.lmp");
    d << "jamfam bench_fire N = " << N << " phi = " << phi << "\n\n" << N << " atoms\n2 atom types\n\n";
    d << "0 1 xlo xhi\n0 1 ylo yhi\n-0.5 0.5 zlo zhi\n\nMasses\n\n1 1\n2 1\n\nAtoms # atomic\n\n";
    char buf[160];
    for (int i = 0; i < N; ++i) {
      Vec<2> x = cfg.x[i];
      cfg.cell().wrap(x);
      std::snprintf(buf, sizeof buf, "%d %d %.17g %.17g 0\n", i + 1, cfg.shat[i] > 1.2 ? 2 : 1, x[0], x[1]);
      d << buf;
    }
  }
  // Tables of V = (1 - r/s)^2 / 2 and F = -dV/dr = (1 - r/s)/s on (0.05 s, s], 20000 points each.
  {
    std::ofstream t(out / "pair.table");
    t.precision(17);
    const int n = 20000;
    for (auto [name, s] : {std::pair{"SS", sS}, std::pair{"SL", 0.5 * (sS + sL)}, std::pair{"LL", sL}}) {
      t << name << "\nN " << n << " R " << s * (0.05 + 0.95 / n) << " " << s << "\n\n";
      char buf[160];
      for (int k = 1; k <= n; ++k) {
        const double r = s * (0.05 + 0.95 * k / n), u = 1 - r / s;
        std::snprintf(buf, sizeof buf, "%d %.17g %.17g %.17g\n", k, r, 0.5 * u * u, u / s);
        t << buf;
      }
      t << "\n";
    }
  }
  // The same FIRE step as jamfam's default: dt = dt_max = 0.5 t0, t0 = sigma_S sqrt(m/eps).
  const FireParams dflt;
  {
    std::ofstream in(out / "in.lmp");
    in.precision(17);
    in << "units lj\ndimension 2\nboundary p p p\natom_style atomic\nread_data "
       << (out / "data.lmp").string() << "\npair_style table linear 20000\n"
       << "pair_coeff 1 1 " << (out / "pair.table").string() << " SS " << sS << "\n"
       << "pair_coeff 1 2 " << (out / "pair.table").string() << " SL " << 0.5 * (sS + sL) << "\n"
       << "pair_coeff 2 2 " << (out / "pair.table").string() << " LL " << sL << "\n"
       << "neighbor " << 0.15 * sS << " bin\nneigh_modify every 1 delay 0 check yes\n"
       << "fix 2d all enforce2d\nthermo 0\ntimestep " << dflt.dt_max * sS << "\n"
       << "min_style fire\nmin_modify integrator eulerimplicit tmax 1.0 halfstepback yes\n";
    for (int r = 0; r < reps; ++r)
      in << "minimize 0 0 " << iters << " " << 10 * iters << "\nvelocity all set 0 0 0\n"
         << "read_dump " << (out / "start.dump").string() << " 0 x y replace yes box no\n";
    std::ofstream dump(out / "start.dump");
    dump << "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n"
         << N << "\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n-0.5 0.5\n"
         << "ITEM: ATOMS id x y\n";
    char buf[160];
    for (int i = 0; i < N; ++i) {
      Vec<2> x = cfg.x[i];
      cfg.cell().wrap(x);
      std::snprintf(buf, sizeof buf, "%d %.17g %.17g\n", i + 1, x[0], x[1]);
      dump << buf;
    }
  }
  // jamfam: FIRE with every stopping rule off but max_iterations.
  FireParams fp;
  fp.f_tol = 1e-300, fp.f_tol_rel = 0, fp.k_tol = 1e-300, fp.k_tol_rel = 0, fp.energy_floor = 0;
  fp.max_iterations = iters;
  std::vector<double> per_iter;
  double energy = 0;
  for (int r = 0; r < reps; ++r) {
    auto c = cfg;
    const auto t0 = std::chrono::steady_clock::now();
    const auto res = relax(c, fp, 0.15);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    per_iter.push_back(s / res.iterations);
    energy = res.energy / N;
  }
  std::sort(per_iter.begin(), per_iter.end());
  std::printf("jamfam_fire_us_per_iteration %.4f\njamfam_final_v_per_n %.6e\n",
              1e6 * per_iter[per_iter.size() / 2], energy);
  return 0;
}
