// What `jamfam check CATALOGUE` verifies in the family tables (docs/catalogue.md, "What check
// verifies"): that every row belongs to a stored family and every reference resolves, that
// each family's stored summary agrees with its own points, that no family is stored twice,
// that each member packing lies on its family, and, for a sample of families, that the
// family re-derived from its snapshot (exact onset, certificate) lies on its stored curve.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "family_record.hpp"
#include "jamfam/storage/catalogue.hpp"

namespace jamfam {

struct FamilyCheckParams {
  // Families re-derived (0: every one), drawn with `seed`; the row checks cover every family.
  long sample = 0;
  std::uint64_t seed = 0;
  int threads = 1;
  // A snapshot is a point of the curve to ~1e-15; the curve read between points (cubic
  // Hermite) is good to ~3e-10: 1e-8 as TraceParams::member_tol and PathParams::check_tol.
  double tol = 1e-8;
  // Two ends of one curve located to event_tol = 1e-12: stored values agree far better.
  double range_tol = 1e-9;
};

// Every problem found, one sentence each naming the family (empty: the tables are
// consistent). Never throws on a damaged table: that is a problem it reports.
std::vector<std::string> family_table_problems(const Catalogue& cat, const FamilyCheckParams& p);

// Re-derives family f at its interior snapshot nearest gamma `near` (its frame): passes when
// it certifies isostatic and lies on f (its key in that window, phi_J on the curve to tol);
// returns (passed, |phi_J - curve|). InvalidArgument if f has no snapshot.
template <int D>
std::pair<bool, double> check_family(const FamilyRecord& f, double near, double tol);

}  // namespace jamfam
