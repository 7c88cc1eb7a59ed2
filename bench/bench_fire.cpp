// FIRE cost per iteration against LAMMPS' FIRE on the same configuration and potential
// (issue 5 target: >= 2x faster at N = 512). Writes the configuration as a LAMMPS data
// file, the harmonic pair law as a fine `pair_style table` and an input script running
// LAMMPS' `min_style fire` for the same number of iterations with the same time step;
// then times jamfam's FIRE (tolerances off, so it runs exactly `iterations` steps).
// bench/bench_lammps.sh runs both and prints the ratio.
//
// usage: bench_fire N PHI ITERATIONS REPEATS OUTDIR
//        bench_fire protocol1 N SEED OUTDIR   (LAMMPS input for the paper's protocol 1 from
//        jamfam's random start of that seed: box compression in steps of 1e-3, FIRE after each,
//        bisection into 1e-16 <= V/N <= 2e-16; bench/bench_lammps.sh times it against jamfam)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "jamfam/solvers/fire.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/protocols/protocol.hpp"

using namespace jamfam;

namespace {
// Data file and pair table for configuration c (diameters fixed; LAMMPS compresses the box).
void write_lammps_system(const Configuration<2>& c, const std::filesystem::path& out) {
  const double sS = c.a, sL = 1.4 * c.a;
  std::ofstream d(out / "data.lmp");
  d.precision(17);
  d << "jamfam protocol-1 start\n\n" << c.N() << " atoms\n2 atom types\n\n0 " << c.L << " xlo xhi\n0 " << c.L
    << " ylo yhi\n-0.5 0.5 zlo zhi\n\nMasses\n\n1 1\n2 1\n\nAtoms # atomic\n\n";
  for (int i = 0; i < c.N(); ++i) {
    Vec<2> x = c.x[i];
    c.cell().wrap(x);
    d << i + 1 << " " << (c.shat[i] > 1.2 ? 2 : 1) << " " << x[0] << " " << x[1] << " 0\n";
  }
  std::ofstream t(out / "pair.table");
  t.precision(17);
  const int n = 20000;
  for (auto [name, s] : {std::pair{"SS", sS}, std::pair{"SL", 0.5 * (sS + sL)}, std::pair{"LL", sL}}) {
    t << name << "\nN " << n << " R " << s * (0.05 + 0.95 / n) << " " << s << "\n\n";
    for (int k = 1; k <= n; ++k) {
      const double r = s * (0.05 + 0.95 * k / n), u = 1 - r / s;
      t << k << " " << r << " " << 0.5 * u * u << " " << u / s << "\n";
    }
    t << "\n";
  }
}

int protocol1_input(int N, std::uint64_t seed, const std::filesystem::path& out) {
  std::filesystem::create_directories(out);
  const Protocol1Params p;
  auto c = random_configuration<2>(N, 0.0, p.phi0, seed);
  write_lammps_system(c, out);
  std::ofstream in(out / "in.lmp");
  in.precision(17);
  const double sS = c.a, sL = 1.4 * c.a;
  in << "units lj\ndimension 2\nboundary p p p\natom_style atomic\nread_data " << (out / "data.lmp").string()
     << "\npair_style table linear 20000\n"
     << "pair_coeff 1 1 " << (out / "pair.table").string() << " SS " << sS << "\n"
     << "pair_coeff 1 2 " << (out / "pair.table").string() << " SL " << 0.5 * (sS + sL) << "\n"
     << "pair_coeff 2 2 " << (out / "pair.table").string() << " LL " << sL << "\n"
     << "neighbor " << p.skin * sS << " bin\nneigh_modify every 1 delay 0 check yes\n"
     << "fix 2d all enforce2d\nthermo 0\ntimestep " << p.fire.dt_max * sS << "\n"
     << "min_style fire\nmin_modify integrator eulerimplicit tmax 1.0 halfstepback yes\n"
     // The paper's rule with jamfam's steps: phi0 = 0.4, d phi = 1e-3, bisection into the
     // [1e-16, 2e-16] window of V/N (LAMMPS' pe is per atom in lj units).
     << "variable phi equal " << p.phi0 << "\nvariable dphi equal " << p.dphi0 << "\nvariable dir equal 1\n"
     << "variable nmin equal 0\n"
     // Stopping: force 2-norm 1e-11 (measured, N = 32: 1e-14 stalls FIRE at jammed minima,
     // 2e6 iterations each and 300x the cost; etol = 1e-12 stops early at V/N ~ 1e-16 and
     // reports a wrong phi_J, 0.732 instead of 0.784 for seed 0).
     << "minimize 0 1e-11 2000000 20000000\n"
     << "label step\n"
     << "variable phinew equal $(v_phi+v_dir*v_dphi)\n"
     << "variable f equal $(sqrt(v_phi/v_phinew))\n"
     << "change_box all x scale ${f} y scale ${f} remap\n"
     << "minimize 0 1e-11 2000000 20000000\n"
     << "variable nmin equal $(v_nmin+1)\n"
     << "variable phi equal ${phinew}\n"
     << "variable v equal $(pe)\n"
     << "if \"${v} >= 1e-16 && ${v} <= 2e-16\" then \"jump SELF done\"\n"
     << "if \"${v} > 2e-16 && ${dir} > 0\" then \"variable dir equal -1\" \"variable dphi equal $(v_dphi*0.5)\"\n"
     << "if \"${v} < 1e-16 && ${dir} < 0\" then \"variable dir equal 1\" \"variable dphi equal $(v_dphi*0.5)\"\n"
     << "if \"${dphi} < 1e-14\" then \"jump SELF done\"\n"
     << "jump SELF step\n"
     << "label done\n"
     << "print \"PROTOCOL1 phi_J ${phi} V/N ${v} minimisations ${nmin}\"\n";
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc == 5 && std::string(argv[1]) == "protocol1")
    return protocol1_input(std::atoi(argv[2]), std::strtoull(argv[3], nullptr, 10), argv[4]);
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
