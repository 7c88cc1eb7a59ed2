// Shear paths across the plane (`jamfam paths`): from a seeded family, the packing is sheared
// in +gamma along its family to the family's high end; at a vertex (a new-contact end) it goes
// on along the family that continues in +gamma there, and so on, until the path has covered
// PathParams::span in gamma past its seed, or a dead end: a force-zero end (a contact opens,
// the packing unjams), no continuation in +gamma (the vertex is a fold of the map), or a
// failure. Where several families continue in +gamma at one vertex the path forks: each
// branch is a path of its own (its rows repeat the shared steps).
//
// The families are found in the catalogue or traced (an explore restricted to the edges
// paths need: the +gamma continuations at the high ends of path families short of the span,
// explore_paths), so a rerun, or a killed run resumed, traces nothing twice and the paths are
// part of the family graph; `jamfam explore` later closes the rest of it.
//
// Gammas along a path are in the path's frame: its seed at the seed packing's gamma in [0, 1),
// every family's gammas shifted by the integer that puts its vertex on the previous family's
// end (families are stored modulo 1, docs/families.md "Identity").
#pragma once
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "explore.hpp"

namespace jamfam {

struct PathParams {
  // The explore that traces the families paths need; its mirror pass is not run (mirror is
  // false here, and ignored).
  ExploreParams explore;
  PathParams() { explore.mirror = false; }
  // Each path is followed this far in gamma past its seed (one period: the whole plane).
  double span = 1.0;
  // 0: a path from every seeded family (every family with no origin family: traced from a
  // catalogued packing); otherwise at most this many, every k-th seeded family by id
  // (evenly over the catalogue's gammas and seeds).
  long max_paths = 0;
  // A path forks at a vertex with several +gamma continuations; at most this many branches
  // per path are followed (the rest end there as "branch-cap").
  long max_branches = 16;
  // Sampled check: every family on a path is re-derived (exact_onset and certificate) at its
  // interior snapshot nearest the middle of the stretch the path covers; the check passes
  // when it certifies isostatic with the family's key there and phi_J on the curve to this
  // (the snapshot is a curve point to ~1e-15; the cubic Hermite read of the curve between
  // points is good to ~3e-10, TraceParams::member_tol).
  double check_tol = 1e-8;

  static constexpr const char* kName = "PathParams";
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v.nested("explore", s.explore);
    v.num("span", s.span, open_closed(0, 10));
    v.integer("max_paths", s.max_paths, ge(0));
    v.integer("max_branches", s.max_branches, closed(1, 1024));
    v.num("check_tol", s.check_tol, open(0, 1e-3));
  }
  void validate() const { params_validate(*this); }
};

// A path's start: a seeded family and the gamma of its seed packing in that family's frame
// (a family traced from a catalogued hyperstatic packing starts at that vertex); offset: the
// integer that takes it to the packing's own gamma in [0, 1), the path's frame.
struct PathSeed {
  long family_id;
  double gamma;
  long offset = 0;
};

// The seeds: the families of fams with no origin family, by id (every k-th if max_paths > 0
// and there are more), each at its start packing's gamma (packing_gamma: id -> gamma).
std::vector<PathSeed> path_seeds(const std::vector<const FamilyRecord*>& fams,
                                 const std::function<double(long)>& packing_gamma, long max_paths);

// The families stored in index that continue f in +gamma at its high end (a vertex): for each
// link of f's high end going +gamma that continues and is not f itself, the family the link
// leads to (FamilyIndex::find_link) and the integer offset that takes a gamma in its frame to
// f's frame (the vertex, f.gamma_max, lies in its range shifted by the offset). Links no
// stored family carries are left out.
struct ForwardLink {
  const FamilyRecord* to;
  long offset;
};
// Whether a link is one a path can take: at the high end, going +gamma, continuing, not the
// family itself.
inline bool is_forward_link(const FamilyLinkRow& l) {
  return l.side == "high" && l.direction == +1 && !l.is_self && l.continues;
}
std::vector<ForwardLink> forward_links(const FamilyRecord& f, const FamilyIndex& index, double tol);

// Explore restricted to paths (implemented with explore_catalogue's rounds): a trace pass, the
// catalogued hyperstatic packings' +gamma continuations, the seeds (path_seeds), then rounds
// tracing the untraced +gamma edges at the high ends of families some path reaches short of
// p.span (and, where no link goes on in +gamma, the vertex expanded directly), until none is
// left. Resumable like explore. Returns the explore's progress and the seeds.
ExploreProgress explore_paths(Catalogue& cat, const PathParams& p, std::vector<PathSeed>& seeds,
                              const std::function<void(const ExploreProgress&)>& report);

// One step of a path: the stretch of one family it runs along, in the path's frame.
struct PathStep {
  long path = 0;    // the seed's index in the seeds (path_seeds order)
  long branch = 0;  // 0 unless the path forked: the branches in link order
  long step = 0;    // 0 for the seed family
  long family_id = 0;
  long offset = 0;  // gamma in the path's frame = gamma in the family's frame + offset
  double gamma_from = 0, phi_from = 0, gamma_to = 0, phi_to = 0;
  // How the step ends: "continues" (a family goes on at the vertex), "span" (the path has
  // covered PathParams::span; gamma_to is there), "unjams" (a force-zero end), "fold" (a
  // vertex with no +gamma continuation), "untraced" (+gamma links no stored family carries:
  // their trace failed), "rattler-cage" (not a vertex: the cage did not close as a simplex),
  // "failure" (a Newton or rank failure end), "period", "branch-cap", "step-cap" (a guard:
  // PathParams::span bounds a path, never reached).
  std::string end;
  std::string end_detail;  // the family's high end detail (the pair, contact or failure)
  // At a "continues" end: the gap between this family's high end and the next one's low end
  // (|gamma| and |phi|, path frame): both are the vertex, located from each family.
  double vertex_dgamma = 0, vertex_dphi = 0;
};

struct PathCheck {
  long checked = 0, passed = 0;
  double max_dphi = 0;       // over the checked: |phi_J - curve| at the snapshot
  std::vector<long> failed;  // family ids that did not pass
};

struct PathResult {
  ExploreProgress explore;
  std::vector<PathSeed> seeds;
  std::vector<PathStep> steps;       // by path, branch, step (each branch from step 0)
  long branches = 0;                 // the branches walked (at least one per path)
  std::map<std::string, long> ends;  // how they end (PathStep::end of each branch's last step)
  PathCheck check;
  // Over the "continues" steps whose next family starts at the vertex (its low end within
  // kPassesThrough of it in gamma): the largest gaps between the two ends.
  double max_vertex_dgamma = 0, max_vertex_dphi = 0;
  long vertices = 0, vertices_within_1e12 = 0;  // those steps, and those meeting to 1e-12 in both
  // Steps whose next family passes through the vertex instead (its range holds the vertex
  // beyond kPassesThrough: an event of that family its tracer stepped over, e.g. a pair that
  // closes and opens again within one continuation step): (family, next family) ids.
  static constexpr double kPassesThrough = 1e-9;
  std::vector<std::pair<long, long>> passes_through;
};

// explore_paths, then every path walked from its seed through the stored families, then the
// sampled check of every family on a path. Uses p.explore.threads for the check too.
PathResult follow_paths(Catalogue& cat, const PathParams& p,
                        const std::function<void(const ExploreProgress&)>& report);

// Writes paths.csv (r.steps; header: the PathStep fields) and summary.json into dir (created
// if missing), both or neither (OutputSet); a target that is a link to one of `inputs` (the
// catalogue) is refused with InvalidArgument.
void write_paths_tables(const PathResult& r, const nlohmann::json& summary, const std::string& dir,
                        const std::vector<std::string>& inputs);

}  // namespace jamfam
