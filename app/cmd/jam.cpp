// `jamfam jam`: certified jammed packings by protocol 1, JSON Lines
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
#include "jamfam/network/network_key.hpp"
#include "jamfam/protocols/onset_finder.hpp"
#include "jamfam/protocols/protocol.hpp"
#include "jamfam/storage/jobs.hpp"

namespace jamfam::cli {
namespace {
struct JamArgs {
  int n = 0;
  double gamma = 0.0;
  long long seed = 0;
  long long count = 1;
  std::string out;
  int threads = kAllCores;
  std::string finish = "fast";
  double phi0 = Protocol1Params{}.phi0;
  double dphi = Protocol1Params{}.dphi0;
  bool trace = false;
  bool quiet = false;
  int dim = 2;
};

template <int D>
int cmd_jam_d(const JamArgs& a);

// One seed's outcome, handed from a worker to the printer.
struct SeedOutcome {
  std::uint64_t seed;
  bool certified;
  std::string text;    // the one-line summary (certified) or the reason (failed)
  std::string record;  // the JSON record (certified only)
};

int cmd_jam(JamArgs a) {
  a.gamma += 0.0;  // -0 is stored as 0 (the record's text must not depend on how it was typed)
  if (a.dim != 2 && a.dim != 3) throw ExitError{2, "--dim must be 2 or 3, got " + std::to_string(a.dim)};
  return a.dim == 2 ? cmd_jam_d<2>(a) : cmd_jam_d<3>(a);
}

OnsetFinderParams jam_params(const JamArgs& a) {
  validate_particle_count(a.n);
  if (!std::isfinite(a.gamma) || std::abs(a.gamma) > kMaxAbsGamma)
    throw ExitError{
        2,
        "--gamma must be a finite number with |gamma| <= 1e3 (the lattice has period 1 in gamma: reduce it)"};
  if (a.seed < 0) throw ExitError{2, "--seed must be >= 0, got " + std::to_string(a.seed)};
  if (a.count < 1 || a.count > 100'000'000)
    throw ExitError{2, "--count must be in [1, 1e8], got " + std::to_string(a.count)};
  if (a.seed > std::numeric_limits<long long>::max() - (a.count - 1))  // the last seed is S + K - 1
    throw ExitError{2, "--seed + --count overflows the seed range [0, 2^63)"};
  OnsetFinderParams fp;
  if (a.finish == "ipopt")
    fp.method = OnsetMethod::Ipopt;
  else if (a.finish == "bisection")
    fp.method = OnsetMethod::FireBisection, fp.protocol.finish = Finish::Bisection;
  else if (a.finish != "fast")
    throw ExitError{2, "--finish must be 'fast', 'bisection' or 'ipopt', got '" + a.finish + "'"};
  fp.protocol.phi0 = a.phi0;
  fp.protocol.dphi0 = a.dphi;
  fp.validate();
  return fp;
}

// The record (jam_record) and one-line summary of a certified seed.
template <int D>
SeedOutcome jam_outcome(std::uint64_t seed, const JamOutcome<D>& r, const OnsetFinderParams& fp, bool trace,
                        double ms) {
  if (r.status != OnsetStatus::Certified) return {seed, false, r.reason, ""};
  const std::string record = jam_record(r, fp, trace).dump();
  const Packing<D>& pk = r.packing;
  char summary[512];
  std::snprintf(summary, sizeof summary,
                "seed %llu: phi_J = %.15f  Nc = %d  N' = %d  rattlers = %d  tau/P = %.4f  key %s  (%.1f ms)",
                static_cast<unsigned long long>(seed), pk.phi, pk.cert.n_contacts, pk.cert.n_backbone,
                static_cast<int>(pk.rattlers.size()), pk.tau_over_p, key_digest(pk.network_key).c_str(), ms);
  return {seed, true, summary, record};
}

// Spheres (D = 3): the cell of physics.md sec. 1 with a3 = (0, 0, L), isostatic count
// 3 N' - 2, rattlers with fewer than 4 contacts; the packing format carries 3-vectors.
template <int D>
int cmd_jam_d(const JamArgs& a) {
  const OnsetFinderParams fp = jam_params(a);
  const nlohmann::json params = jam_provenance_params(fp);
  const int threads = resolve_threads(a.threads);
  Output out(a.out);
  long failed = 0, certified = 0;
  double cpu_total = 0.0;
  std::mutex cpu_mu;
  run_ordered(
      a.count, threads,
      [&](long k) -> SeedOutcome {
        const auto seed = static_cast<std::uint64_t>(a.seed + k);
        const auto t0 = std::chrono::steady_clock::now();
        auto r = jam_seed<D>(a.n, a.gamma, seed, fp, params);
        const double ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        {
          std::lock_guard<std::mutex> lock(cpu_mu);
          cpu_total += ms;
        }
        return jam_outcome<D>(seed, r, fp, a.trace, ms);
      },
      [&](long, SeedOutcome r) {
        if (!r.certified) {
          ++failed;
          std::cerr << "seed " << r.seed << ": FAILED: " << r.text << '\n';
          return;
        }
        ++certified;
        if (!a.quiet) std::cerr << r.text << '\n';
        out.line(r.record);
      });
  out.commit();
  std::fprintf(stderr,
               "jam%s: N = %d, gamma = %g: %ld/%lld certified, %ld failed; %.2f ms per packing (wall, summed "
               "over threads)\n",
               D == 3 ? " (3D)" : "", a.n, a.gamma, certified, a.count, failed,
               cpu_total / static_cast<double>(a.count));
  return failed > 0 ? 3 : 0;
}
}  // namespace

Command add_jam(CLI::App& app) {
  auto ja = std::make_shared<JamArgs>();
  auto* jam = app.add_subcommand(
      "jam", "certified jammed packings by protocol 1 (compression at fixed gamma), JSON Lines");
  jam->add_option("--n", ja->n, "number of disks N (even; half small, half large)")->required();
  jam->add_option("--gamma", ja->gamma, "shear strain gamma of the Lees-Edwards cell (any finite real)")
      ->required();
  jam->add_option("--seed", ja->seed, "first seed S (packings from seeds S ... S+K-1)")->required();
  jam->add_option("--count", ja->count, "number of seeds K")->capture_default_str();
  jam->add_option("-o,--output", ja->out,
                  "output file (JSON Lines; written to a temporary file next to it, renamed when done; - or "
                  "none: stdout)");
  jam->add_option("--dim", ja->dim, "dimension: 2 (disks) or 3 (spheres, the paper's appendix A)")
      ->capture_default_str();
  jam->add_option("--threads", ja->threads,
                  "worker threads (default: all cores); results do not depend on it");
  jam->add_option(
         "--finish", ja->finish,
         "onset finder: 'fast' (FIRE, early Newton), 'bisection' (FIRE to the 1e-16 window) or 'ipopt' "
         "(max phi as an NLP from the same random start; another packing)")
      ->capture_default_str();
  jam->add_option("--phi0", ja->phi0, "packing fraction of the random start (< 0.5)")->capture_default_str();
  jam->add_option("--dphi", ja->dphi, "initial compression step d phi")->capture_default_str();
  jam->add_flag("--trace", ja->trace,
                "add each protocol step (phi, dphi, V/N, l, FIRE iterations) to the record");
  jam->add_flag("-q,--quiet", ja->quiet, "no per-packing summary on stderr");
  return {jam, [ja] { return cmd_jam(*ja); }};
}

}  // namespace jamfam::cli
