// `jamfam paths`: shear paths across the plane from the seeded families (resumable)
// Binds the options to the library's params, validates, makes one library call, writes.
#include "paths.hpp"

#include <CLI/CLI.hpp>
#include <memory>

#include "cli.hpp"
#include "commands.hpp"
#include "jamfam/base/output_file.hpp"

namespace jamfam::cli {
namespace {
struct PathArgs {
  std::string cat, out;
  double span = PathParams{}.span;
  long max_paths = 0, max_branches = PathParams{}.max_branches;
  bool quiet = false;
  int dim = 0;
  int threads = kAllCores;
};

int cmd_paths(const PathArgs& a) {
  if (!fs::exists(a.cat)) throw ExitError{4, "catalogue '" + a.cat + "' does not exist"};
  PathParams p;
  if (!(std::isfinite(a.span) && a.span > 0 && a.span <= 10))
    throw ExitError{2, "--span must be a finite number in (0, 10], got " + fmt_g(a.span)};
  if (a.max_paths < 0)
    throw ExitError{2,
                    "--max-paths must be >= 0 (0: every seeded family), got " + std::to_string(a.max_paths)};
  if (a.max_branches < 1 || a.max_branches > 1024)
    throw ExitError{2, "--max-branches must be in [1, 1024], got " + std::to_string(a.max_branches)};
  p.span = a.span, p.max_paths = a.max_paths, p.max_branches = a.max_branches;
  p.explore.threads = resolve_threads(a.threads);
  p.validate();
  const std::string out =
      a.out.empty() ? (fs::path("results") / "paths" / fs::path(a.cat).stem()).string() : a.out;
  require_dim(Catalogue::open_read_only(a.cat), a.dim, a.cat);
  Catalogue cat = Catalogue::open(a.cat, 0, 0, false);
  double last = -1e9;
  const auto r = follow_paths(cat, p, [&](const ExploreProgress& e) {
    if (a.quiet || e.elapsed_s - last < 10.0) return;
    last = e.elapsed_s;
    std::fprintf(stderr, "paths: round %ld, %ld families traced from vertices, %.0f s\n", e.rounds,
                 e.families, e.elapsed_s);
  });
  nlohmann::json s;
  s["params"] = params_to_json(p);
  s["catalogue"] = utf8_text(a.cat);
  s["paths"] = r.seeds.size();
  s["branches"] = r.branches;
  s["steps"] = r.steps.size();
  s["path_ends"] = r.ends;
  s["explore"] = {{"families_from_packings", r.explore.seeded.families},
                  {"families_from_vertices", r.explore.families},
                  {"rounds", r.explore.rounds},
                  {"duplicates", r.explore.duplicates},
                  {"vertices_expanded", r.explore.vertices_expanded},
                  {"hyperstatic_vertices", r.explore.hyperstatic_vertices},
                  {"failures", r.explore.failures.size()},
                  {"elapsed_s", r.explore.elapsed_s}};
  s["vertex_match"] = {{"vertices", r.vertices},
                       {"within_1e-12", r.vertices_within_1e12},
                       {"max_dgamma", r.max_vertex_dgamma},
                       {"max_dphi", r.max_vertex_dphi},
                       {"next_family_passes_through", r.passes_through}};
  s["check"] = {{"checked", r.check.checked},
                {"passed", r.check.passed},
                {"max_dphi", r.check.max_dphi},
                {"failed_family_ids", r.check.failed}};
  write_paths_tables(r, s, out, {a.cat});
  std::fprintf(
      stderr,
      "paths: %zu paths (%ld branches, %zu steps) over span %g; %ld families traced from vertices in "
      "%ld rounds (%zu edges failed); ends %s; consecutive families meet to 1e-12 at %ld of %ld vertices "
      "(at most %.2g in gamma, %.2g in phi; %zu more where the next family passes through); check "
      "%ld of %ld families certified on their curve; wrote %s\n",
      r.seeds.size(), r.branches, r.steps.size(), p.span, r.explore.families, r.explore.rounds,
      r.explore.failures.size(), nlohmann::json(r.ends).dump().c_str(), r.vertices_within_1e12, r.vertices,
      r.max_vertex_dgamma, r.max_vertex_dphi, r.passes_through.size(), r.check.passed, r.check.checked,
      out.c_str());
  for (long id : r.check.failed)
    std::fprintf(stderr, "paths: family %ld did not re-derive on its curve at its snapshot\n", id);
  return r.check.failed.empty() ? 0 : 1;
}
}  // namespace

Command add_paths(CLI::App& app) {
  auto a = std::make_shared<PathArgs>();
  auto* sub = app.add_subcommand(
      "paths",
      "shear paths across the plane: from each seeded family, follow the families that continue in +gamma "
      "at its vertices until a span or a dead end (traces the families needed; resumable)");
  sub->add_option("CATALOGUE", a->cat, "catalogue file")->required();
  sub->add_option("--span", a->span,
                  "follow each path this far in gamma past its seed, in (0, 10] (default 1)");
  sub->add_option("--max-paths", a->max_paths,
                  "at most this many paths, every k-th seeded family by id (default 0: every seeded family)");
  sub->add_option("--max-branches", a->max_branches,
                  "branches followed per path where it forks, in [1, 1024] (default " +
                      std::to_string(PathParams{}.max_branches) + ")");
  sub->add_option("--out", a->out,
                  "output directory for paths.csv and summary.json (default results/paths/<catalogue name>)");
  sub->add_option("--threads", a->threads,
                  "worker threads tracing and checking (default: all cores); results do not depend on it");
  sub->add_flag("-q,--quiet", a->quiet, "no progress");
  sub->add_option("--dim", a->dim,
                  "dimension the catalogue must hold: 2 or 3 (default: the catalogue's own)");
  return {sub, [a] { return cmd_paths(*a); }};
}

}  // namespace jamfam::cli
