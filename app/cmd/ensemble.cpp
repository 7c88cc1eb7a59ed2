// `jamfam ensemble`: protocol-1 and protocol-2/3 trajectories over many seeds (resumable CSV)
// Binds the options to the library's params, validates, makes one library call, prints.
#include "ensemble.hpp"

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <set>

#include "catalogue_stats.hpp"
#include "cli.hpp"
#include "commands.hpp"
#include "family_tables.hpp"
#include "jamfam/base/parallel.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/protocols/onset_finder.hpp"
#include "jamfam/protocols/protocol.hpp"
#include "jamfam/statistics/stats.hpp"
#include "jamfam/storage/check.hpp"
#include "jamfam/storage/export.hpp"
#include "theory_tables.hpp"
#include "trace.hpp"

namespace jamfam::cli {
namespace {
struct EnsembleArgs {
  int n = 0;
  std::string seeds, gamma, phi, out;
  double dgamma = 1e-3, gamma_max = 2.0;
  int threads = kAllCores;
  bool quiet = false, pure = false;
  int dim = 2;
};

int cmd_ensemble(const EnsembleArgs& a) {
  validate_particle_count(a.n);
  if (a.dim != 2 && a.dim != 3) throw ExitError{2, "--dim must be 2 or 3, got " + std::to_string(a.dim)};
  EnsembleParams p;
  p.N = a.n;
  p.dim = a.dim;
  std::tie(p.seed_lo, p.seed_hi) = parse_seed_range(a.seeds);
  if (!a.gamma.empty()) p.p1_gammas = parse_gammas(a.gamma);
  if (!a.phi.empty()) p.p2_phis = parse_number_list(a.phi, "--phi", 0.0, 1.0);
  if (p.p1_gammas.empty() && p.p2_phis.empty())
    throw ExitError{2, "give --gamma (protocol 1), --phi (protocol 2) or both"};
  for (double v : p.p2_phis)
    if (!(v > p.protocol.compression.phi0 && v < 1.0))
      throw ExitError{
          2, "--phi: " + fmt_g(v) + " is not in (phi0 = " + fmt_g(p.protocol.compression.phi0) + ", 1)"};
  if (!(a.dgamma > 0 && a.dgamma <= 0.01))
    throw ExitError{2, "--dgamma must be in (0, 0.01], got " + fmt_g(a.dgamma)};
  if (!(a.gamma_max > 0 && a.gamma_max <= 100))
    throw ExitError{2, "--gamma-max must be in (0, 100], got " + fmt_g(a.gamma_max)};
  p.protocol.dgamma = a.dgamma;
  p.protocol.gamma_max = a.gamma_max;
  if (a.pure) {
    if (p.p2_phis.empty()) throw ExitError{2, "--pure needs --phi (the packing fractions to shear)"};
    p.protocol.deformation = Deformation::PureShear;
  }
  p.threads = resolve_threads(a.threads);
  const auto t0 = std::chrono::steady_clock::now();
  auto report = [&](const EnsembleProgress& pr) {
    if (a.quiet) return;
    std::string st;
    for (const auto& [k, v] : pr.status) st += " " + k + " " + std::to_string(v);
    std::fprintf(stderr, "%s: %ld/%ld seeds (%ld already done) %.0f s:%s\n", pr.part.c_str(), pr.done,
                 pr.total, pr.skipped, pr.elapsed_s, st.c_str());
  };
  run_ensemble(a.out, p, report);
  std::fprintf(stderr, "ensemble: N = %d written to %s in %.1f s\n", a.n, a.out.c_str(),
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return 0;
}
}  // namespace

Command add_ensemble(CLI::App& app) {
  auto ena = std::make_shared<EnsembleArgs>();
  auto* ens = app.add_subcommand(
      "ensemble",
      "many protocol-1 and protocol-2 trajectories for the paper's statistics (CSV, resumable): P1, C1, "
      "C2, M2/M1, l1, l2, strain to jam");
  ens->add_option("--n", ena->n, "number of disks N (even)")->required();
  ens->add_option("--seeds", ena->seeds, "seed range A:B (seeds A ... B-1)")->required();
  ens->add_option("--gamma", ena->gamma, "protocol 1 at these strains: list and grids, e.g. 0,0.1:0.5:0.1");
  ens->add_option("--phi", ena->phi,
                  "protocol 2 at these packing fractions (one compression pass per seed, sheared at each)");
  ens->add_option("--dgamma", ena->dgamma, "protocol-2 strain step")->capture_default_str();
  ens->add_option("--gamma-max", ena->gamma_max, "protocol-2 strain cap (censored beyond)")
      ->capture_default_str();
  ens->add_option("--threads", ena->threads,
                  "worker threads (default: all cores); results do not depend on it");
  ens->add_option("--out", ena->out, "run directory (p1.csv, p2.csv; an existing run there is resumed)")
      ->required();
  ens->add_option("--dim", ena->dim, "dimension: 2 (disks) or 3 (spheres)")->capture_default_str();
  ens->add_flag("--pure", ena->pure,
                "the --phi runs use pure shear (protocol 3, the paper's appendix C), written to p3.csv");
  ens->add_flag("-q,--quiet", ena->quiet, "no progress");
  return {ens, [ena] { return cmd_ensemble(*ena); }};
}

}  // namespace jamfam::cli
