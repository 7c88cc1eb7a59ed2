// `jamfam shear`: protocol 2 (simple shear) or 3 (pure shear) at fixed phi until the packing jams
// Binds the options to the library's params, validates, makes one library call, prints.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>

#include "cli.hpp"
#include "commands.hpp"
#include "jamfam/base/parallel.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/protocols/protocol.hpp"
#include "jamfam/storage/jobs.hpp"

namespace jamfam::cli {
namespace {
struct ShearArgs {
  int n = 0;
  double phi = 0.0, dgamma = 1e-3, gamma_max = 2.0;
  long long seed = 0, count = 1;
  int threads = kAllCores;
  std::string out;
  bool pure = false;
  int dim = 2;
};

template <int D>
int cmd_shear_d(const ShearArgs& a);

int cmd_shear(const ShearArgs& a) {
  if (a.dim != 2 && a.dim != 3) throw ExitError{2, "--dim must be 2 or 3, got " + std::to_string(a.dim)};
  return a.dim == 2 ? cmd_shear_d<2>(a) : cmd_shear_d<3>(a);
}

// One seed's protocol-2/3 outcome, handed from a worker to the printer.
struct SeedLine {
  std::uint64_t seed;
  Protocol2Status status;
  std::string text;    // gamma_j and phi_J (jammed), or the failure's reason
  std::string record;  // the JSON record (jammed only)
};

template <int D>
int cmd_shear_d(const ShearArgs& a) {
  validate_particle_count(a.n);
  if (!std::isfinite(a.phi)) throw ExitError{2, "--phi must be a finite number"};
  if (a.seed < 0) throw ExitError{2, "--seed must be >= 0, got " + std::to_string(a.seed)};
  if (a.count < 1 || a.count > 100'000'000) throw ExitError{2, "--count must be in [1, 1e8]"};
  if (a.seed > std::numeric_limits<long long>::max() - (a.count - 1))  // the last seed is S + K - 1
    throw ExitError{2, "--seed + --count overflows"};
  Protocol2Params p;
  p.dgamma = a.dgamma;
  p.gamma_max = a.gamma_max;
  if (a.pure) p.deformation = Deformation::PureShear;
  p.validate();
  if (!(a.phi > p.compression.phi0 && a.phi < 1.0))
    throw ExitError{2, "--phi must be in (phi0 = " + std::to_string(p.compression.phi0) + ", 1)"};
  const nlohmann::json params = params_to_json(p);
  Output out(a.out);
  long jammed = 0, censored = 0, by_compression = 0, failed = 0;
  run_ordered(
      a.count, resolve_threads(a.threads),
      [&](long k) -> SeedLine {
        const auto seed = static_cast<std::uint64_t>(a.seed + k);
        auto r = shear_seed<D>(a.n, a.phi, seed, p, params);
        if (r.status != Protocol2Status::Jammed) return {seed, r.status, r.reason, ""};
        char buf[200];
        std::snprintf(buf, sizeof buf, "gamma_j = %.12f phi_J = %.15f", r.run.gamma_j, r.packing.phi);
        return {seed, r.status, buf, to_json(r.packing).dump()};
      },
      [&](long, SeedLine r) {
        std::cerr << "seed " << r.seed << ' ' << to_string(r.status) << ' ' << r.text << '\n';
        switch (r.status) {
          case Protocol2Status::Jammed:
            ++jammed;
            out.line(r.record);
            break;
          case Protocol2Status::Censored:
          case Protocol2Status::CensoredSelfImage:
            ++censored;
            break;
          case Protocol2Status::JammedByCompression:
            ++by_compression;
            break;
          case Protocol2Status::Failed:
            ++failed;
            break;
        }
      });
  out.commit();
  std::fprintf(stderr,
               "shear: N = %d, phi = %g: %ld jammed by shear, %ld jammed by compression, %ld not jammed by "
               "gamma_max = %g (censored), %ld failed\n",
               a.n, a.phi, jammed, by_compression, censored, a.gamma_max, failed);
  return failed > 0 ? 3 : 0;
}
}  // namespace

Command add_shear(CLI::App& app) {
  auto sa = std::make_shared<ShearArgs>();
  auto* sh = app.add_subcommand("shear",
                                "protocol 2: compress at gamma = 0 to phi, then simple shear until the "
                                "packing jams (certified, JSON Lines)");
  sh->add_option("--n", sa->n, "number of disks N (even)")->required();
  sh->add_option("--phi", sa->phi, "packing fraction held fixed during the shear")->required();
  sh->add_option("--seed", sa->seed, "first seed S (seeds S ... S+K-1)")->required();
  sh->add_option("--count", sa->count, "number of seeds K")->capture_default_str();
  sh->add_option("--dgamma", sa->dgamma, "strain step (the paper: < 1e-3)")->capture_default_str();
  sh->add_option("--gamma-max", sa->gamma_max, "strain cap: not jammed by then is reported as censored")
      ->capture_default_str();
  sh->add_option("--threads", sa->threads, "worker threads (default: all cores)");
  sh->add_option("-o,--output", sa->out, "output file for the jammed packings (JSON Lines; default stdout)");
  sh->add_option("--dim", sa->dim, "dimension: 2 (disks) or 3 (spheres; simple shear in x, gradient in y)")
      ->capture_default_str();
  sh->add_flag(
      "--pure", sa->pure,
      "protocol 3: pure shear (sides L (1 + e), L/(1 + e)) instead of simple shear; censored before a "
      "disk meets its own image");
  return {sh, [sa] { return cmd_shear(*sa); }};
}

}  // namespace jamfam::cli
