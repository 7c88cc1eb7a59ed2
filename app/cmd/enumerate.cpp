// `jamfam enumerate`: protocol 1 over seeds x gamma into an SQLite catalogue (resumable)
// Binds the options to the library's params, validates, makes one library call, prints.
#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <memory>
#include <mutex>
#include <set>

#include "catalogue_stats.hpp"
#include "cli.hpp"
#include "commands.hpp"
#include "ensemble.hpp"
#include "family_tables.hpp"
#include "jamfam/base/parallel.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/protocols/onset_finder.hpp"
#include "jamfam/protocols/protocol.hpp"
#include "jamfam/statistics/stats.hpp"
#include "jamfam/storage/check.hpp"
#include "jamfam/storage/export.hpp"
#include "jamfam/storage/packing.hpp"
#include "theory_tables.hpp"
#include "trace.hpp"

namespace jamfam::cli {
namespace {
struct EnumArgs {
  int n = 0;
  std::string gamma, seeds, catalogue, shard = "1/1", finish = "fast";
  bool finish_given = false;
  std::string protocol;  // Protocol1Params fields as a JSON object, or @FILE holding one
  int threads = kAllCores;
  bool quiet = false;
  int dim = 2;
};

int cmd_enumerate(const EnumArgs& a) {
  EnumerateParams p;
  validate_particle_count(a.n);
  p.N = a.n;
  p.gammas = parse_gammas(a.gamma);
  std::tie(p.seed_lo, p.seed_hi) = parse_seed_range(a.seeds);
  std::tie(p.shard, p.shards) = parse_shard(a.shard);
  p.threads = resolve_threads(a.threads);
  if (a.finish == "fast")
    p.protocol.finish = Finish::Fast;
  else if (a.finish == "bisection")
    p.protocol.finish = Finish::Bisection;
  else
    throw ExitError{2, "--finish must be 'fast' or 'bisection', got '" + a.finish + "'"};
  if (!a.protocol.empty()) {
    std::string text = a.protocol, ctx = "--protocol";
    if (text[0] == '@') {
      const std::string path = text.substr(1);
      if (path.empty()) throw ExitError{2, "--protocol @FILE: the file name is missing"};
      ctx = "--protocol @" + path;
      std::error_code ec;
      if (!fs::is_regular_file(path, ec)) throw ExitError{4, ctx + ": not a readable file"};
      std::ifstream in(path);
      text.assign(std::istreambuf_iterator<char>(in), {});
      if (!in && !in.eof()) throw ExitError{4, ctx + ": cannot read it"};
    }
    // Strictly, as records are read: a duplicate key or a number beyond double is refused.
    const nlohmann::json j = parse_record_text(text, ctx);
    const Finish given = p.protocol.finish;
    params_from_json(p.protocol, j, ctx);  // unknown or out-of-range fields: FormatError, exit 2
    if (a.finish_given && p.protocol.finish != given)
      throw ExitError{2, ctx + " sets finish to '" + to_string(p.protocol.finish) + "' but --finish is '" +
                             a.finish + "'"};
  }
  p.validate();
  const fs::path cp(a.catalogue);
  if (cp.has_parent_path() && !fs::is_directory(cp.parent_path()))
    throw ExitError{4, "catalogue directory '" + cp.parent_path().string() + "' does not exist"};
  if (a.dim != 2 && a.dim != 3) throw ExitError{2, "--dim must be 2 or 3, got " + std::to_string(a.dim)};
  p.dim = a.dim;
  // A refused resume leaves the file as it was: checked before it is opened for writing.
  if (fs::exists(a.catalogue) && fs::is_regular_file(a.catalogue) && fs::file_size(a.catalogue) > 0)
    require_same_protocol(Catalogue::open_read_only(a.catalogue), p);
  Catalogue cat = Catalogue::open(a.catalogue, a.dim, p.N, true);
  const auto [lo, hi] = p.shard_range();
  // The run's full params (EnumerateParams' field list: N, dim, gammas, seeds, shard, threads,
  // batch, protocol) and the seeds this shard does.
  nlohmann::json info = params_to_json(p);
  info["command"] = "enumerate";
  info["shard_seeds"] = {lo, hi};
  info["version"] = JAMFAM_VERSION;
  const long run = cat.begin_run(info);
  Progress prog(a.quiet);
  const auto sum = enumerate(cat, p, [&](const EnumerateProgress& e) { prog(e); });
  cat.end_run(run, {{"done", sum.progress.done},
                    {"skipped", sum.progress.skipped},
                    {"certified", sum.progress.certified},
                    {"hyperstatic", sum.progress.hyperstatic},
                    {"failed", sum.progress.failed},
                    {"elapsed_s", sum.progress.elapsed_s},
                    {"insert_s", sum.insert_seconds},
                    {"batches", sum.batches}});
  std::fprintf(
      stderr,
      "enumerate: N = %d, %zu gamma values, shard %s seeds [%llu, %llu): %ld run (%ld already in "
      "the catalogue), "
      "%ld certified (%ld hyperstatic), %ld failed in %.1f s wall (%.2f s in %ld insert transactions)\n",
      p.N, p.gammas.size(), a.shard.c_str(), static_cast<unsigned long long>(lo),
      static_cast<unsigned long long>(hi), sum.progress.done, sum.progress.skipped, sum.progress.certified,
      sum.progress.hyperstatic, sum.progress.failed, sum.progress.elapsed_s, sum.insert_seconds, sum.batches);
  if (!a.quiet) print_catalogue_summary(cat);
  return 0;
}
}  // namespace

Command add_enumerate(CLI::App& app) {
  auto ea = std::make_shared<EnumArgs>();
  auto* en = app.add_subcommand(
      "enumerate", "protocol 1 from every seed at every gamma into an SQLite catalogue (resumable)");
  en->add_option("--n", ea->n, "number of disks N (even)")->required();
  en->add_option("--gamma", ea->gamma,
                 "gamma values: a list 0.1,0.2 and/or grids start:stop:step (stop inclusive)")
      ->required();
  en->add_option("--seeds", ea->seeds, "seed range A:B (seeds A ... B-1)")->required();
  en->add_option("-c,--catalogue", ea->catalogue, "catalogue file (created if missing; re-running resumes)")
      ->required();
  en->add_option("--shard", ea->shard, "run block k of K of the seed range (cluster arrays), e.g. 3/10")
      ->capture_default_str();
  en->add_option("--threads", ea->threads,
                 "worker threads (default: all cores); results do not depend on it");
  en->add_option("--dim", ea->dim, "dimension: 2 (disks) or 3 (spheres)")->capture_default_str();
  en->add_option("--finish", ea->finish, "onset finish: fast or bisection")
      ->capture_default_str()
      ->each([ea](const std::string&) { ea->finish_given = true; });
  en->add_option("--protocol", ea->protocol,
                 "protocol 1's params over the defaults, a JSON object of Protocol1Params fields or @FILE "
                 "holding one, e.g. '{\"dphi0\": 0.002, \"fire\": {\"n_delay\": 2}}' (docs/core.md); "
                 "recorded in the catalogue, which refuses a resume with other params");
  en->add_flag("-q,--quiet", ea->quiet, "no progress bar and no summary table");
  return {en, [ea] { return cmd_enumerate(*ea); }};
}

}  // namespace jamfam::cli
