// `jamfam trace`: every catalogued packing's family phi(gamma) by continuation (resumable)
// Binds the options to the library's params, validates, makes one library call, prints.
#include "trace.hpp"

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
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
#include "theory_tables.hpp"

namespace jamfam::cli {
namespace {
struct TraceArgs {
  std::string cat;
  double step = 0.0;
  bool quiet = false;
  int dim = 0;
  int threads = kAllCores;
  std::string shard, out;          // --shard k/K --out FILE
  std::vector<std::string> merge;  // --merge SHARD...
};

// Progress on stderr: a live line on a terminal, a line every 10 s otherwise.
std::function<void(const TraceProgress&)> progress(bool quiet, const char* what) {
  const bool tty = isatty(fileno(stderr)) != 0;
  auto last = std::make_shared<double>(-1e9);
  return [=](const TraceProgress& t) {
    if (quiet) return;
    const double rate = t.elapsed_s > 0 ? static_cast<double>(t.families) / t.elapsed_s : 0.0;
    if (tty) {
      std::fprintf(stderr, "\r%s: %ld families, %ld/%ld packings done, %.0f families/s   ", what, t.families,
                   t.seeds_done, t.seeds_total, rate);
    } else if (t.elapsed_s - *last >= 10.0) {
      *last = t.elapsed_s;
      std::fprintf(stderr, "%s: %ld families, %ld/%ld packings done\n", what, t.families, t.seeds_done,
                   t.seeds_total);
    }
  };
}

int cmd_trace(const TraceArgs& a, std::optional<double> max_step) {
  if (!fs::exists(a.cat)) throw ExitError{4, "catalogue '" + a.cat + "' does not exist"};
  // Everything is validated before the catalogue is opened for writing: a refused run leaves
  // the file as it was (not even switched to WAL).
  TraceParams p;
  if (max_step) {  // given: ContinuationParams' own bound (finite, in (0, 0.25]) decides
    if (!(std::isfinite(*max_step) && *max_step > 0 && *max_step <= 0.25))
      throw ExitError{2, "--max-step must be a finite number in (0, 0.25], got " + fmt_g(*max_step)};
    p.continuation.max_step = *max_step;
    p.continuation.initial_step = std::min(p.continuation.initial_step, *max_step);
  }
  p.validate();
  const int threads = resolve_threads(a.threads);
  if (!a.shard.empty() && !a.merge.empty())
    throw ExitError{2, "--shard and --merge cannot be given together"};
  if (a.shard.empty() != a.out.empty()) throw ExitError{2, "--shard k/K and --out FILE go together"};
  const bool tty = isatty(fileno(stderr)) != 0 && !a.quiet;
  if (!a.shard.empty()) {
    // One shard: the catalogue is only read; the traces go to their own file.
    const auto [k, K] = parse_shard(a.shard);
    const Catalogue src = Catalogue::open_read_only(a.cat);
    require_dim(src, a.dim, a.cat);
    if (fs::exists(a.out) && fs::equivalent(a.out, a.cat))
      throw ExitError{2, "--out '" + a.out + "' is the catalogue itself"};
    const fs::path out(a.out);
    if (out.has_parent_path() && !fs::is_directory(out.parent_path()))
      throw ExitError{4, "--out: directory '" + out.parent_path().string() + "' does not exist"};
    Catalogue sh = Catalogue::open(a.out, src.dim(), src.N(), true);
    const auto r = trace_shard(src, sh, p, k, K, progress(a.quiet, "trace shard"), threads);
    if (tty) std::fprintf(stderr, "\n");
    std::fprintf(
        stderr,
        "trace --shard %d/%d: %ld traces into '%s' (%ld packings in the shard, %ld with a failure end "
        "or a trace error); in %.2f s\n",
        k, K, r.families, a.out.c_str(), r.seeds_total, r.failures, r.elapsed_s);
    return 0;
  }
  require_dim(Catalogue::open_read_only(a.cat), a.dim, a.cat);
  std::vector<Catalogue> shard_files;
  for (const auto& f : a.merge) {
    if (!fs::exists(f)) throw ExitError{4, "--merge: trace shard '" + f + "' does not exist"};
    if (fs::equivalent(f, a.cat)) throw ExitError{2, "--merge: '" + f + "' is the catalogue itself"};
    shard_files.push_back(Catalogue::open_read_only(f));
  }
  TraceShards shards;
  if (!shard_files.empty()) {
    std::vector<const Catalogue*> ptrs;
    for (const auto& c : shard_files) ptrs.push_back(&c);
    shards = TraceShards(ptrs, Catalogue::open_read_only(a.cat), p);
  }
  Catalogue cat = Catalogue::open(a.cat, 0, 0, false);
  const auto r =
      trace_catalogue(cat, p, progress(a.quiet, "trace"), threads, a.merge.empty() ? nullptr : &shards);
  if (tty) std::fprintf(stderr, "\n");
  if (r.removed > 0)
    std::fprintf(stderr,
                 "trace: removed %ld families stored twice (two writers at once, before the writer lock)\n",
                 r.removed);
  std::fprintf(stderr,
               "trace: %ld new families (%ld catalogued packings on them, %ld with a failure end or a trace "
               "error); %ld new packings on families traced before; %ld seeds on an already stored curve; "
               "%ld hyperstatic packings (vertices, not traced); in %.2f s\n",
               r.families, r.members, r.failures, r.attached, r.duplicates, r.vertices, r.elapsed_s);
  if (!a.merge.empty())
    std::fprintf(stderr, "trace --merge: %ld of those traces taken from %zu shard files, %ld traced here\n",
                 r.reused, a.merge.size(), r.families + r.duplicates - r.reused);
  return 0;
}
}  // namespace

Command add_trace(CLI::App& app) {
  auto a = std::make_shared<TraceArgs>();
  auto* trc = app.add_subcommand(
      "trace", "trace every catalogued packing's geometrical family phi(gamma) by continuation (resumable)");
  trc->add_option("CATALOGUE", a->cat, "catalogue file")->required();
  auto* step = trc->add_option("--max-step", a->step,
                               "largest continuation step in gamma, in (0, 0.25] (default " +
                                   fmt_g(ContinuationParams{}.max_step) + ")");
  trc->add_flag("-q,--quiet", a->quiet, "no progress");
  trc->add_option(
      "--threads", a->threads,
      "worker threads (default: all cores); the families, their ids and every table do not depend on it");
  trc->add_option("--dim", a->dim,
                  "dimension the catalogue must hold: 2 or 3 (default: the catalogue's own)");
  trc->add_option("--shard", a->shard,
                  "k/K: trace only the packings whose id is k - 1 modulo K, into the file --out (the "
                  "catalogue is only read; resumable); then --merge the K files (docs/cluster.md)");
  trc->add_option("--out", a->out, "the trace shard file --shard writes (created if missing)");
  trc->add_option("--merge", a->merge,
                  "trace shard files (from --shard): a trace pass that takes each packing's trace from them "
                  "where they have it; the same families, ids and tables as one pass")
      ->expected(1, -1);
  return {trc, [a, step] {
            return cmd_trace(*a, step->count() > 0 ? std::optional<double>(a->step) : std::nullopt);
          }};
}

}  // namespace jamfam::cli
