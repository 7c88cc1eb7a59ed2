// The landscape walk on a catalogue (`jamfam walk`): the closure at one gamma
// (walk_closure, walk.hpp) from the catalogue's packings there, its new packings stored in
// table walk_packings (found by the walk: no hits, so the basin statistics stay the seeds'),
// and the run in table walks (docs/walk.md, docs/catalogue.md).
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "jamfam/storage/catalogue.hpp"
#include "walk.hpp"

namespace jamfam {

struct WalkPackingRow {
  long id = 0;
  double gamma = 0.0;
  std::string network_key;
  double phi = 0.0, tau_over_p = 0.0, sxy_over_p = 0.0;
  bool hyperstatic = false;
  int n_self_stresses = 1;
  std::string record;
};

// The walk packings (all, or at one gamma), in (gamma, id) order; none if the catalogue has
// no walk tables.
std::vector<WalkPackingRow> walk_packings(const Catalogue& cat, std::optional<double> gamma = std::nullopt);

struct WalkRun {
  double gamma = 0.0;
  long starts = 0;                   // packings the walk started from (catalogued at gamma, or 1)
  bool from_protocol1 = false;       // none were: it started from one protocol-1 packing
  long packings = 0;                 // packings in the closure
  long seeded = 0;                   // of them already catalogued by seeds at gamma
  long stored = 0;                   // new walk packings stored by this run
  long walk_known = 0;               // already stored by an earlier walk
  std::vector<long> seeded_missing;  // catalogued (isostatic) packings at gamma not in the closure: ids
  long vertices = 0, edges = 0;
  bool closed = false;
  std::vector<std::string> failures;
  double elapsed_s = 0.0;
};

// Walks the landscape at `gamma` from every packing the catalogue holds there (seeded and
// walk packings; if none, from one protocol-1 packing: the first certified isostatic one of
// seeds 0, 1, ...), stores the new packings and the run in one transaction (a kill loses the
// run in progress, nothing stored before; rerunning is the resume), and says how the closure
// compares with the seeded packings at gamma. max_packings: 0 for no limit.
WalkRun walk_catalogue(
    Catalogue& cat, double gamma, const WalkParams& p, long max_packings, int threads,
    const std::function<void(const WalkLevel&)>& report = [](const WalkLevel&) {});

}  // namespace jamfam
