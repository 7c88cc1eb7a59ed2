// `jamfam explore`: trace every edge of the family graph not yet traced (resumable)
// Binds the options to the library's params, validates, makes one library call, prints.
#include "explore.hpp"

#include <CLI/CLI.hpp>
#include <memory>
#include <optional>

#include "cli.hpp"
#include "commands.hpp"

namespace jamfam::cli {
namespace {
struct ExploreArgs {
  std::string cat;
  long max_families = 0;
  double gamma_span = 0.0, step = 0.0;
  bool quiet = false, no_mirror = false;
  int dim = 0;
  int threads = kAllCores;
};

int cmd_explore(const ExploreArgs& a, bool span_given, bool step_given) {
  if (!fs::exists(a.cat)) throw ExitError{4, "catalogue '" + a.cat + "' does not exist"};
  ExploreParams p;
  if (a.max_families < 0)
    throw ExitError{2, "--max-families must be >= 0 (0: no limit), got " + std::to_string(a.max_families)};
  p.max_families = a.max_families;
  p.threads = resolve_threads(a.threads);
  p.mirror = !a.no_mirror;
  auto& cp = p.trace.continuation;
  if (span_given) {
    if (!(std::isfinite(a.gamma_span) && a.gamma_span > 0 && a.gamma_span <= 10))
      throw ExitError{2, "--gamma-span must be a finite number in (0, 10], got " + fmt_g(a.gamma_span)};
    cp.gamma_span = a.gamma_span;
  }
  if (step_given) {
    if (!(std::isfinite(a.step) && a.step > 0 && a.step <= 0.25))
      throw ExitError{2, "--max-step must be a finite number in (0, 0.25], got " + fmt_g(a.step)};
    cp.max_step = a.step;
    cp.initial_step = std::min(cp.initial_step, a.step);
  }
  p.validate();
  require_dim(Catalogue::open_read_only(a.cat), a.dim, a.cat);
  Catalogue cat = Catalogue::open(a.cat, 0, 0, false);
  double last = -1e9;
  const auto r = explore_catalogue(cat, p, [&](const ExploreProgress& e) {
    if (a.quiet || e.elapsed_s - last < 10.0) return;
    last = e.elapsed_s;
    std::fprintf(stderr, "explore: round %ld, %ld families from vertices, %.0f s\n", e.rounds, e.families,
                 e.elapsed_s);
  });
  std::fprintf(
      stderr,
      "explore: trace pass %ld new families from packings; %ld rounds, %ld new families from "
      "vertices, %ld edges led to stored curves, %ld vertices expanded directly (%ld links there did not "
      "continue), %ld hyperstatic packings expanded as vertices (%ld skipped), %ld mirror rounds (%ld of the "
      "new "
      "families are mirror images), %zu edges failed; %s (%ld untraced edges left); in %.2f s\n",
      r.seeded.families, r.rounds, r.families, r.duplicates, r.vertices_expanded, r.links_superseded,
      r.hyperstatic_vertices, r.hyperstatic_skipped, r.mirror_rounds, r.mirror_families, r.failures.size(),
      r.closed ? "the graph is closed" : "stopped by --max-families", r.pending, r.elapsed_s);
  for (const auto& f : r.failures)
    if (f.packing_id != 0)
      std::fprintf(stderr, "explore: edge from hyperstatic packing %ld not traced: %s\n", f.packing_id,
                   f.reason.c_str());
    else if (f.side == "mirror")
      std::fprintf(stderr, "explore: mirror image of family %ld not traced: %s\n", f.family_id,
                   f.reason.c_str());
    else
      std::fprintf(stderr, "explore: edge from family %ld (%s end) not traced: %s\n", f.family_id,
                   f.side.c_str(), f.reason.c_str());
  return 0;
}
}  // namespace

Command add_explore(CLI::App& app) {
  auto a = std::make_shared<ExploreArgs>();
  auto* sub = app.add_subcommand(
      "explore",
      "trace every family the catalogue's families lead to at their new-contact ends (the family graph), "
      "until none is left or a budget is spent (resumable)");
  sub->add_option("CATALOGUE", a->cat, "catalogue file")->required();
  sub->add_option("--max-families", a->max_families,
                  "stop after this many families reached from vertices (default 0: no limit)");
  auto* span = sub->add_option("--gamma-span", a->gamma_span,
                               "trace each family at most this far in gamma from its start, in (0, 10] "
                               "(default " +
                                   fmt_g(ContinuationParams{}.gamma_span) + ": one period)");
  auto* step = sub->add_option("--max-step", a->step,
                               "largest continuation step in gamma, in (0, 0.25] (default " +
                                   fmt_g(ContinuationParams{}.max_step) + ")");
  sub->add_option(
      "--threads", a->threads,
      "worker threads tracing each round's edges (default: all cores); results do not depend on it");
  sub->add_flag(
      "--no-mirror", a->no_mirror,
      "do not trace the mirror images (x -> -x, gamma -> -gamma) of families whose mirror partner is "
      "not stored (default: traced, and their edges followed, so the map is mirror closed)");
  sub->add_flag("-q,--quiet", a->quiet, "no progress");
  sub->add_option("--dim", a->dim,
                  "dimension the catalogue must hold: 2 or 3 (default: the catalogue's own)");
  return {sub, [a, span, step] { return cmd_explore(*a, span->count() > 0, step->count() > 0); }};
}

}  // namespace jamfam::cli
