// `jamfam walk`: every jammed packing at one gamma, by the landscape walk (docs/walk.md)
// Binds the options to the library's params, validates, makes one library call, prints.
#include <CLI/CLI.hpp>
#include <chrono>
#include <memory>

#include "cli.hpp"
#include "commands.hpp"
#include "walk_store.hpp"

namespace jamfam::cli {
namespace {
struct WalkArgs {
  std::string cat, gamma, rule = "vertices";
  long max_packings = 0;
  int depth = 1, dim = 0;
  int threads = kAllCores;
  bool quiet = false;
};

int cmd_walk(const WalkArgs& a) {
  if (!fs::exists(a.cat)) throw ExitError{4, "catalogue '" + a.cat + "' does not exist"};
  const auto g = parse_gammas(a.gamma);
  if (g.size() != 1) throw ExitError{2, "--gamma for walk takes one value, got '" + a.gamma + "'"};
  if (a.max_packings < 0)
    throw ExitError{2, "--max-packings must be >= 0 (0: no limit), got " + std::to_string(a.max_packings)};
  WalkParams p;
  if (a.rule != "vertices" && a.rule != "neighbours")
    throw ExitError{2, "--rule must be 'vertices' or 'neighbours', got '" + a.rule + "'"};
  p.all_vertices = a.rule == "vertices";
  if (a.depth < 1 || a.depth > 4)
    throw ExitError{2, "--depth must be in [1, 4], got " + std::to_string(a.depth)};
  if (a.depth != 1 && p.all_vertices) throw ExitError{2, "--depth applies to --rule neighbours"};
  p.depth = a.depth;
  p.validate();
  {
    const Catalogue ro = Catalogue::open_read_only(a.cat);
    require_dim(ro, a.dim, a.cat);
  }
  Catalogue cat = Catalogue::open(a.cat, 0, 0, false);
  const auto t0 = std::chrono::steady_clock::now();
  double last = 0.0;
  const WalkRun r =
      walk_catalogue(cat, g.front(), p, a.max_packings, resolve_threads(a.threads), [&](const WalkLevel& l) {
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (a.quiet || s - last < 10.0) return;
        last = s;
        std::fprintf(stderr, "walk: level %d, %ld vertices (%ld queued), %ld packings, %.0f s\n", l.level,
                     l.vertices, l.queued, l.packings, s);
      });
  if (!a.quiet) {
    std::fprintf(
        stderr,
        "walk: gamma = %s, from %ld packing(s)%s: %ld packings (%ld seeded, %ld from earlier walks, %ld "
        "new and stored), %ld vertices, %ld edges; %s; %zu failures; in %.2f s\n",
        fmt_g(r.gamma).c_str(), r.starts,
        r.from_protocol1 ? " (one protocol-1 packing: none catalogued)" : "", r.packings, r.seeded,
        r.walk_known, r.stored, r.vertices, r.edges, r.closed ? "closed" : "stopped by --max-packings",
        r.failures.size(), r.elapsed_s);
    if (!r.seeded_missing.empty()) {
      std::fprintf(stderr, "walk: %zu catalogued isostatic packings at this gamma are not in the closure:",
                   r.seeded_missing.size());
      for (long id : r.seeded_missing) std::fprintf(stderr, " %ld", id);
      std::fprintf(stderr, "\n");
    }
    for (const auto& f : r.failures) std::fprintf(stderr, "walk: %s\n", f.c_str());
  }
  return 0;
}
}  // namespace

Command add_walk(CLI::App& app) {
  auto a = std::make_shared<WalkArgs>();
  auto* sub =
      app.add_subcommand("walk",
                         "every jammed packing at one gamma by the landscape walk: exact edges and "
                         "vertices from the catalogue's packings there; new packings stored (no hits)");
  sub->add_option("CATALOGUE", a->cat, "catalogue file")->required();
  sub->add_option("--gamma", a->gamma, "the shear strain to walk at (one value)")->required();
  sub->add_option("--max-packings", a->max_packings,
                  "stop once this many packings are held (default 0: no limit)");
  sub->add_option("--rule", a->rule,
                  "'vertices' (default: every vertex of the edge graph, complete where measured) or "
                  "'neighbours' (packings only: down an edge, up every rising edge)");
  sub->add_option("--depth", a->depth, "vertices to descend before climbing, --rule neighbours (default 1)");
  sub->add_option("--threads", a->threads,
                  "worker threads expanding each level of the walk (default: all cores); results do not "
                  "depend on it");
  sub->add_option("--dim", a->dim,
                  "dimension the catalogue must hold: 2 or 3 (default: the catalogue's own)");
  sub->add_flag("-q,--quiet", a->quiet, "no summary");
  return {sub, [a] { return cmd_walk(*a); }};
}

}  // namespace jamfam::cli
