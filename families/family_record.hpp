// A traced family (trace.hpp) as stored in a catalogue's family tables (family_store.hpp;
// schema: docs/families.md): plain rows, no geometry types.
#pragma once
#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace jamfam {

struct FamilyPointRow {
  double gamma, phi, dphi_dgamma, sxy_over_p, tau_over_p, min_force, min_gap;
};
struct FamilyLinkRow {
  std::string side;  // "low" or "high"
  double gamma;
  std::string network_key;
  int direction;
  bool is_self;
  // false: the link's network does not continue from the vertex (found by `jamfam explore`
  // expanding the vertex directly: several pairs close there); not an edge of the graph.
  bool continues = true;
};
// A family is one curve of gamma modulo 1 (docs/families.md, "Identity"). Its gammas are
// stored in the canonical frame: shifted by an integer so that gamma_min lies in
// [-kFrameSlack, 1 - kFrameSlack). The contact network is fixed along the family, but its key
// (which reduces gamma to [0, 1)) changes in each integer window of gamma the family crosses:
// window_keys holds the key in each window k (gamma in [k, k + 1)).
struct FamilyWindowKey {
  long k;
  std::string network_key;
};
struct FamilyRecord {
  long id = 0;
  std::string network_key;  // the canonical key: the key in window 0
  long start_packing_id = 0;
  double gamma_min = 0, gamma_max = 0, phi_min = 0, phi_max = 0;
  std::string end_low, end_high, detail_low, detail_high;
  bool fit_ok = false;
  double A = NAN, gamma0 = NAN, phi0 = NAN, fit_rms = NAN, fit_max_residual = NAN;
  double sigma_A = NAN, sigma_gamma0 = NAN, sigma_phi0 = NAN;
  std::string params;                           // ContinuationParams as JSON
  std::string end_low_record, end_high_record;  // jamfam.packing/1 records at the ends
  std::vector<FamilyPointRow> points;           // sorted by gamma
  std::vector<FamilyLinkRow> links;
  std::vector<long> members;                 // catalogued packings on this family
  std::vector<FamilyWindowKey> window_keys;  // by k; includes k = 0
  // An interior point of the curve (the middle point), and the key of its mirror image
  // (x -> -x at -probe_gamma): the mirror family is the one through (-probe_gamma, probe_phi)
  // with that key. mirror_family_id: that family (the family itself if symmetric), 0 while
  // it is not traced.
  double probe_gamma = NAN, probe_phi = NAN;
  std::string mirror_key;
  long mirror_family_id = 0;
  // Origin: 0 for a family traced from a catalogued packing (start_packing_id); otherwise the
  // family it was reached from by `jamfam explore` and the side ("low" / "high") of the
  // vertex (that family's new-contact end) it left from (start_packing_id is then 0).
  long origin_family_id = 0;
  std::string origin_side;
  // Positions at a coarse stride along the curve: JSON {gamma, a, positions}, by gamma.
  std::vector<std::pair<double, std::string>> snapshots;
};

}  // namespace jamfam
