// `jamfam explore`: trace every edge of the family graph not yet traced (resumable)
// Binds the options to the library's params, validates, makes one library call, prints.
#include "explore.hpp"

#include <CLI/CLI.hpp>
#include <memory>
#include <optional>

#include "cli.hpp"
#include "commands.hpp"
#include "explore_work.hpp"

namespace jamfam::cli {
namespace {
struct ExploreArgs {
  std::string cat;
  long max_families = 0;
  double gamma_span = 0.0, step = 0.0;
  bool quiet = false, no_mirror = false;
  int dim = 0;
  int threads = kAllCores;
  std::string plan;                  // --plan FILE
  std::vector<std::string> results;  // --results FILE...
  long plan_min = 1;
};

struct ExploreWorkArgs {
  std::string plan, shard, out;
  int threads = kAllCores;
  bool quiet = false;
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
  if (a.plan_min < 1) throw ExitError{2, "--plan-min must be >= 1, got " + std::to_string(a.plan_min)};
  if (a.plan_min != 1 && a.plan.empty()) throw ExitError{2, "--plan-min needs --plan FILE"};
  if (!a.plan.empty() && fs::exists(a.plan) && fs::is_directory(a.plan))
    throw ExitError{4, "--plan '" + a.plan + "' is a directory"};
  const Catalogue ro = Catalogue::open_read_only(a.cat);
  require_dim(ro, a.dim, a.cat);
  std::vector<Catalogue> result_files;
  for (const auto& f : a.results) {
    if (!fs::exists(f)) throw ExitError{4, "--results: explore results '" + f + "' do not exist"};
    if (fs::equivalent(f, a.cat)) throw ExitError{2, "--results: '" + f + "' is the catalogue itself"};
    result_files.push_back(Catalogue::open_read_only(f));
  }
  ExploreResults results;
  ExploreWork work;
  if (!result_files.empty()) {
    std::vector<const Catalogue*> ptrs;
    for (const auto& c : result_files) ptrs.push_back(&c);
    results = ExploreResults(ptrs, ro.dim(), ro.N(), p);
    work.results = &results;
  }
  work.plan = a.plan;
  work.plan_min = a.plan_min;
  const bool with_work = !a.plan.empty() || !result_files.empty();
  Catalogue cat = Catalogue::open(a.cat, 0, 0, false);
  double last = -1e9;
  const auto r = explore_catalogue(
      cat, p,
      [&](const ExploreProgress& e) {
        if (a.quiet || e.elapsed_s - last < 10.0) return;
        last = e.elapsed_s;
        std::fprintf(stderr, "explore: round %ld, %ld families from vertices, %.0f s\n", e.rounds, e.families,
                     e.elapsed_s);
      },
      with_work ? &work : nullptr);
  if (r.seeded.removed > 0)
    std::fprintf(stderr,
                 "explore: removed %ld families stored twice (two writers at once, before the writer lock)\n",
                 r.seeded.removed);
  if (with_work)
    std::fprintf(stderr, "explore: %ld items taken from %zu results files (of the %zu results they hold)\n",
                 r.from_results, result_files.size(), results.size());
  if (r.planned > 0) {
    std::fprintf(stderr,
                 "explore: stopped before a batch of %ld items no results file holds (%ld families stored by "
                 "this run, in %.2f s): plan written to '%s'; compute it with jamfam explore-work, then run "
                 "explore again with their results (docs/cluster.md)\n",
                 r.planned, r.families + r.seeded.families, r.elapsed_s, a.plan.c_str());
    return 0;
  }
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

int cmd_explore_work(const ExploreWorkArgs& a) {
  if (!fs::exists(a.plan)) throw ExitError{4, "explore plan '" + a.plan + "' does not exist"};
  const auto [k, K] = parse_shard(a.shard);
  if (fs::exists(a.out) && fs::equivalent(a.out, a.plan)) throw ExitError{2, "--out is the plan itself"};
  if (fs::is_directory(a.out)) throw ExitError{4, "--out '" + a.out + "' is a directory, not a results file"};
  const ExplorePlan plan = read_explore_plan(a.plan);
  const int threads = resolve_threads(a.threads);
  const auto r = explore_work(plan, a.out, k, K, threads);
  if (!a.quiet)
    std::fprintf(
        stderr,
        "explore-work --shard %d/%d: %ld of the plan's %ld items in the shard, %ld already in '%s', %ld "
        "computed (%ld of them failed, stored as such) in %.2f s\n",
        k, K, r.share, r.items, r.present, a.out.c_str(), r.computed, r.failed, r.elapsed_s);
  return 0;
}

Command add_explore(CLI::App& app) {
  auto a = std::make_shared<ExploreArgs>();
  auto* sub = app.add_subcommand(
      "explore",
      "trace every family the catalogue's families lead to at their new-contact ends (the family graph), "
      "until none is left or a budget is spent (resumable)");
  sub->add_option("CATALOGUE", a->cat, "catalogue file")->required();
  sub->add_option("--max-families", a->max_families,
                  "stop after the round in which this many families reached from vertices are stored "
                  "(checked between rounds; default 0: no limit)");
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
  sub->add_option("--plan", a->plan,
                  "explore across nodes: stop before the first batch with --plan-min items or more that no "
                  "results file holds, and write them to this plan file for jamfam explore-work (no plan "
                  "written: the graph is closed or the budget spent; docs/cluster.md)");
  sub->add_option("--results", a->results,
                  "results files of jamfam explore-work: an item they hold is taken from them, not computed "
                  "(the catalogue gets what computing it gives)");
  sub->add_option("--plan-min", a->plan_min,
                  "with --plan: a batch with fewer missing items than this is computed here (default 1)");
  return {sub, [a, span, step] { return cmd_explore(*a, span->count() > 0, step->count() > 0); }};
}

Command add_explore_work(CLI::App& app) {
  auto a = std::make_shared<ExploreWorkArgs>();
  auto* sub =
      app.add_subcommand("explore-work",
                         "compute one shard of an explore plan (jamfam explore --plan) into a results "
                         "file, for explore --results (resumable; docs/cluster.md)");
  sub->add_option("PLAN", a->plan, "plan file written by jamfam explore --plan")->required();
  sub->add_option("--shard", a->shard, "k/K: the plan's items whose index is k - 1 modulo K")->required();
  sub->add_option("--out", a->out, "results file (created if missing; a rerun computes only what it lacks)")
      ->required();
  sub->add_option("--threads", a->threads,
                  "worker threads (default: all cores); results do not depend on it");
  sub->add_flag("-q,--quiet", a->quiet, "no summary");
  return {sub, [a] { return cmd_explore_work(*a); }};
}

}  // namespace jamfam::cli
