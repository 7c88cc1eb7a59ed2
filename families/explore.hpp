// Exploring the family graph (`jamfam explore`): vertices are the new-contact ends where
// families meet, edges the families; every edge a traced family's end lists (a link: a
// network that continues from the vertex, docs/families.md "Links") and that no stored family
// carries is traced from the vertex, until no such edge is left (the graph is closed) or a
// budget is spent. Then (ExploreParams::mirror) the mirror image of every family whose
// partner is not stored, and the edges of those, until the map is closed under both. Uses the same
// continuation as `jamfam trace` (it runs a trace pass first, so every catalogued packing seeds or joins a
// family), and the same identity: an edge is traced when no stored family passes through the vertex with the
// link's key and phi.
//
// Order: rounds; each round takes the untraced edges present at its start in (family id,
// side, link) order, so the families added and their ids depend only on the catalogue.
// Each round is one transaction: a run killed at any moment loses at most the round in
// progress and resumes with it, giving the families and ids of one run.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "trace.hpp"

namespace jamfam {

struct ExploreParams {
  TraceParams trace;
  // Stop after the round (or phase) in which the families reached from vertices reach this
  // many (0: no limit). Checked between rounds only, so a run may add more than this; a rerun
  // then goes on as one run would (the same families and ids).
  long max_families = 0;
  // The continuation starts an edge this far in gamma from its vertex, on the continuing
  // network (Newton): far enough that the dropped pair's gap (~1e-7 times its opening rate)
  // is well above the touch tolerance 1e-11, close enough that no other event intervenes.
  double vertex_offset = 1e-7;
  // Close the map under the mirror x -> -x too (gamma -> -gamma): once no edge is left, every
  // family whose mirror partner is not stored has its mirror image traced (from the mirrored
  // snapshot nearest its probe point), and the new families' edges are followed in turn. The
  // exact set is mirror symmetric; a seeding that hit a family but not its image (a small
  // basin at -gamma) misses the image's whole component otherwise.
  bool mirror = true;
  // Worker threads tracing the edges of a round (results are stored in edge order: the same
  // families and ids for any count).
  int threads = 1;

  static constexpr const char* kName = "ExploreParams";
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v.nested("trace", s.trace);
    v.integer("max_families", s.max_families, ge(0));
    v.num("vertex_offset", s.vertex_offset, open(0, 1e-3));
    v.boolean("mirror", s.mirror);
    v.integer("threads", s.threads, closed(1, 1024));
  }
  void validate() const { params_validate(*this); }
};

// An edge that could not be traced from its vertex, and why (when its vertex could not be
// expanded either: a link that does not continue at a vertex whose expansion worked is not a
// failure, it is counted in links_superseded).
struct ExploreFailure {
  long family_id;  // the vertex: the family's end (family_id, side), or
  std::string side;
  std::string network_key;
  std::string reason;
  int failed_direction = 0;
  long packing_id = 0;  // ... a catalogued hyperstatic packing (family_id 0)
};

struct ExploreProgress {
  TraceProgress seeded;           // the trace pass that runs first
  long rounds = 0;                // rounds of edge tracing
  long families = 0;              // new families reached from vertices
  long duplicates = 0;            // edges whose trace was a stored curve (not stored again)
  long pending = 0;               // untraced edges left when it stopped (0: closed)
  long vertices_expanded = 0;     // vertices whose continuations were decided directly
  long links_superseded = 0;      // links at those vertices that did not continue
  long hyperstatic_vertices = 0;  // catalogued hyperstatic packings expanded as vertices
  long hyperstatic_skipped = 0;   // ... not expanded (more than 3 contacts beyond isostatic)
  long mirror_rounds = 0;         // rounds of mirror images traced (ExploreParams::mirror)
  long mirror_families = 0;       // new families traced as the mirror image of a stored one
  bool closed = false;            // no untraced edge left apart from the failed ones
  long planned = 0;               // items written to the plan (ExploreWork): stopped for them
  long from_results = 0;          // items whose results came from the results files (ExploreWork)
  std::vector<ExploreFailure> failures;
  double elapsed_s = 0.0;
};

// The continuations of a vertex (a family's new-contact end record, as stored) decided
// directly: every isostatic sub-network of the vertex's network (dropping 1 to 3 contacts,
// leaving no particle with D contacts or fewer), put p.vertex_offset off the vertex in each
// direction by Newton, that re-derives there as a certified isostatic onset of itself (every
// force positive, every dropped pair open): the link rule to all orders. It decides degenerate
// vertices (a force zero there too) by the sign each quantity takes off the vertex, and
// vertices where several pairs close at once. Returns each start and its network key; the
// family whose end it is, going back, is among them.
template <int D>
std::vector<std::pair<Configuration<D>, std::string>> vertex_continuations(const std::string& vertex,
                                                                           const ExploreParams& p);

// The family off the vertex `vertex` (a new-contact end record, as stored) on the
// sub-network of its network whose key is `key`, traced from p.vertex_offset off the vertex in
// `direction` (+1: increasing gamma). NumericError if no sub-network has the key, Newton fails
// there, or the start re-derives another network.
template <int D>
FamilyRecord trace_from_vertex(const std::string& vertex, const std::string& key, int direction,
                               const ExploreParams& p);

class ExploreResults;  // explore_work.hpp

// Explore across nodes (docs/cluster.md "Explore"): every piece of an explore's work is a pure
// item (explore_work.hpp), a function of its input and the params only. With `results`, an
// item a results file holds is taken from it, not computed (the catalogue gets what it would
// get computing it). With a plan path, the first batch of items with at least plan_min items
// no results file holds is written there (write_explore_plan) and the explore stops before it
// (ExploreProgress::planned; everything before is committed): `jamfam explore-work` computes
// the plan's items in shards, and explore is run again with their results. A run that closes
// the graph writes no plan.
struct ExploreWork {
  const ExploreResults* results = nullptr;
  std::string plan;   // "" : compute every missing item here
  long plan_min = 1;  // a batch with fewer missing items is computed here
};

// work: see ExploreWork; nullptr: compute everything here.
ExploreProgress explore_catalogue(Catalogue& cat, const ExploreParams& p,
                                  const std::function<void(const ExploreProgress&)>& report,
                                  const ExploreWork* work = nullptr);

// A point of family f as a configuration: its interior snapshot (not an end's: an end is a
// vertex, hyperstatic there, or a force zero) nearest gamma `near` (f's frame), with the cell
// and diameters of f's end record; mirror: its image x -> -x at -gamma (a point of the mirror
// family). Snapshots hold unwrapped positions, valid in any frame. Every family has one, its
// start point; InvalidArgument if not.
template <int D>
Configuration<D> snapshot_configuration(const FamilyRecord& f, double near, bool mirror);

}  // namespace jamfam
