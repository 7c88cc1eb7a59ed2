// `jamfam trace`: every catalogued packing's family phi(gamma) by continuation (resumable)
// Binds the options to the library's params, validates, makes one library call, prints.
#include "trace.hpp"

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cstdint>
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
int cmd_trace(const std::string& catalogue, std::optional<double> max_step, bool quiet, int dim,
              int threads_opt) {
  if (!fs::exists(catalogue)) throw ExitError{4, "catalogue '" + catalogue + "' does not exist"};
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
  const int threads = resolve_threads(threads_opt);
  require_dim(Catalogue::open_read_only(catalogue), dim, catalogue);
  Catalogue cat = Catalogue::open(catalogue, 0, 0, false);
  const bool tty = isatty(fileno(stderr)) != 0;
  double last = -1e9;
  const auto r = trace_catalogue(
      cat, p,
      [&](const TraceProgress& t) {
        if (quiet) return;
        const double rate = t.elapsed_s > 0 ? t.families / t.elapsed_s : 0.0;
        if (tty) {
          std::fprintf(stderr, "\rtrace: %ld families, %ld/%ld packings on a family, %.0f families/s   ",
                       t.families, t.seeds_done, t.seeds_total, rate);
        } else if (t.elapsed_s - last >= 10.0) {
          last = t.elapsed_s;
          std::fprintf(stderr, "trace: %ld families, %ld/%ld packings on a family\n", t.families,
                       t.seeds_done, t.seeds_total);
        }
      },
      threads);
  if (tty && !quiet) std::fprintf(stderr, "\n");
  std::fprintf(stderr,
               "trace: %ld new families (%ld catalogued packings on them, %ld with a failure end or a trace "
               "error); %ld new packings on families traced before; %ld seeds on an already stored curve; "
               "%ld hyperstatic packings (vertices, not traced); in %.2f s\n",
               r.families, r.members, r.failures, r.attached, r.duplicates, r.vertices, r.elapsed_s);
  return 0;
}
}  // namespace

Command add_trace(CLI::App& app) {
  struct Args {
    std::string cat;
    double step = 0.0;
    bool quiet = false;
    int dim = 0;
    int threads = kAllCores;
  };
  auto a = std::make_shared<Args>();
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
  return {trc, [a, step] {
            return cmd_trace(a->cat, step->count() > 0 ? std::optional<double>(a->step) : std::nullopt,
                             a->quiet, a->dim, a->threads);
          }};
}

}  // namespace jamfam::cli
