// Exploring the family graph (`jamfam explore`): vertices are the new-contact ends where
// families meet, edges the families; every edge a traced family's end lists (a link: a
// network that continues from the vertex, docs/families.md "Links") and that no stored family
// carries is traced from the vertex, until no such edge is left (the graph is closed) or a
// budget is spent. Uses the same continuation as `jamfam trace` (it runs a trace pass first,
// so every catalogued packing seeds or joins a family), and the same identity: an edge is
// traced when no stored family passes through the vertex with the link's key and phi.
//
// Order: rounds; each round takes the untraced edges present at its start in (family id,
// side, link) order, so the families added and their ids depend only on the catalogue.
// Each family is one transaction: a run killed at any moment resumes where it stopped.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "trace.hpp"

namespace jamfam {

struct ExploreParams {
  TraceParams trace;
  // Stop after this many families reached from vertices (0: no limit).
  long max_families = 0;
  // The continuation starts an edge this far in gamma from its vertex, on the continuing
  // network (Newton): far enough that the dropped pair's gap (~1e-7 times its opening rate)
  // is well above the touch tolerance 1e-11, close enough that no other event intervenes.
  double vertex_offset = 1e-7;

  static constexpr const char* kName = "ExploreParams";
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v.nested("trace", s.trace);
    v.integer("max_families", s.max_families, ge(0));
    v.num("vertex_offset", s.vertex_offset, open(0, 1e-3));
  }
  void validate() const { params_validate(*this); }
};

// An edge that could not be traced from its vertex, and why.
struct ExploreFailure {
  long family_id;
  std::string side;
  std::string network_key;
  std::string reason;
};

struct ExploreProgress {
  TraceProgress seeded;  // the trace pass that runs first
  long rounds = 0;       // rounds of edge tracing
  long families = 0;     // new families reached from vertices
  long duplicates = 0;   // edges whose trace was a stored curve (not stored again)
  long pending = 0;      // untraced edges left when it stopped (0: closed)
  bool closed = false;   // no untraced edge left apart from the failed ones
  std::vector<ExploreFailure> failures;
  double elapsed_s = 0.0;
};

ExploreProgress explore_catalogue(Catalogue& cat, const ExploreParams& p,
                                  const std::function<void(const ExploreProgress&)>& report);

}  // namespace jamfam
