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
};
struct FamilyRecord {
  long id = 0;
  std::string network_key;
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
  std::vector<long> members;  // catalogued packings on this family
  // Positions at a coarse stride along the curve: JSON {gamma, a, positions}, by gamma.
  std::vector<std::pair<double, std::string>> snapshots;
};

}  // namespace jamfam
