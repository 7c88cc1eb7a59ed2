// `jamfam check`: re-derive a stored packing from gamma, diameters and positions alone and
// compare with what the record claims.
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "jamfam/network/network.hpp"
#include "jamfam/storage/packing.hpp"

namespace jamfam {

// Tolerances of the comparison, stated once. A stored exact onset re-solves with Newton in
// zero iterations (its contacts touch to ~1e-16), so:
struct CheckTolerances {
  double start_residual = 1e-12;  // max|g_c| of the stored positions: above this they are not an exact onset
  double phi = 1e-12;             // |phi(stored) - phi(from diameters)|
  double force = 1e-9;            // forces at P = 1 are O(0.1) and re-derived to ~1e-13
  double stress = 1e-9;           // stress and tau/P at P = 1, same reason
  double gap = 1e-9;              // certificate.min_gap: re-derived from the same positions
};

struct CheckReport {
  bool ok = false;                    // certified AND consistent with every stored field
  bool certified = false;             // the re-derived packing is a certified jammed packing
  std::vector<std::string> problems;  // each disagreement or certificate failure, in words
  double phi = NAN;
  std::string network_key;
};

// Re-derives with the Newton and certificate params recorded in the record's provenance
// (rederive_params, packing.hpp). Throws FormatError for a record that cannot be read.
template <int D>
CheckReport check_packing(const nlohmann::json& record, const CheckTolerances& tol = {});
// The same with the given params instead of the recorded ones.
template <int D>
CheckReport check_packing_with(const nlohmann::json& record, const RederiveParams& rp,
                               const CheckTolerances& tol = {});

}  // namespace jamfam
