// Tracing the families of a catalogue (`jamfam trace`): every catalogued packing not yet on
// a known family seeds one; both branches are continued to their ends; every catalogued
// packing with the same key lying on the curve becomes a member (so two seeds on one
// family give one family). Each family is one transaction: a killed run resumes.
#pragma once
#include <functional>

#include "continuation.hpp"
#include "family_record.hpp"
#include "jamfam/storage/catalogue.hpp"
#include "jamfam/storage/packing.hpp"

namespace jamfam {

// A gamma reduced modulo 1 (gamma + k) is exact to ~1e-16 |k|; an end located to event_tol
// = 1e-12 is inside the family's range if within this of it.
inline constexpr double kGammaRoundOff = 1e-12;

struct TraceParams {
  ContinuationParams continuation;
  // A catalogued packing with the family's key is on the family when its phi_J agrees with
  // the curve, interpolated (cubic Hermite with d phi/d gamma) at its gamma modulo 1, to
  // member_tol. The curve is exact to ~1e-15 at its points; the interpolation error between
  // points was measured at up to 3e-10 with the default max_step 0.01 (bench_families); the
  // catalogue keeps same-key packings more than 1e-9 apart as separate (flagged) rows.
  double member_tol = 1e-8;

  static constexpr const char* kName = "TraceParams";
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v.nested("continuation", s.continuation);
    v.num("member_tol", s.member_tol, open(0, 1e-3));
  }
  void validate() const { params_validate(*this); }
};

struct TraceProgress {
  long families = 0, members = 0, seeds_done = 0, seeds_total = 0, failures = 0;
  double elapsed_s = 0.0;
};

// The family through the exact onset `start` (certified, re-derived with rp: the params its
// record was made with) as a storable record (members and start_packing_id left for the caller).
template <int D>
FamilyRecord trace_family(const Configuration<D>& start, const ContinuationParams& p,
                          const RederiveParams& rp = {});

// phi of the family at gamma (modulo 1), by cubic Hermite interpolation of its points; NAN
// if gamma + k is outside [gamma_min, gamma_max] for every integer k.
double family_phi_at(const FamilyRecord& f, double gamma);

TraceProgress trace_catalogue(Catalogue& cat, const TraceParams& p,
                              const std::function<void(const TraceProgress&)>& report);

}  // namespace jamfam
