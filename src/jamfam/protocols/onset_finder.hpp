// The onset finders behind one interface (issue 6): from seed -> random start at gamma ->
// a certified exact onset or a failure with its reason, whatever the method.
//  - FireBisection: protocol 1 with the paper's bisection into [1e-16, 2e-16], then Newton;
//  - FireNewton:    protocol 1 with the early Newton finish (the default; docs/methods.md);
//  - Ipopt:         the NLP max a under no-overlap constraints from the same random start
//                   (onset_ipopt.hpp), then Newton. It finds another packing than FIRE from
//                   the same start (another path through configuration space).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "jamfam/protocols/protocol.hpp"
#include "jamfam/solvers/onset_ipopt.hpp"

namespace jamfam {

enum class OnsetMethod { FireBisection, FireNewton, Ipopt };
std::string to_string(OnsetMethod m);
OnsetMethod onset_method_from_string(
    const std::string& s);  // "bisection" | "fast" | "ipopt"; InvalidArgument otherwise

struct OnsetFinderParams {
  OnsetMethod method = OnsetMethod::FireNewton;
  Protocol1Params protocol;  // the random start (phi0), FIRE, Newton, certificate for every method
  IpoptOnsetParams ipopt;

  static constexpr const char* kName = "OnsetFinderParams";
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v.choice(
        "method", s.method, [](OnsetMethod m) { return to_string(m); }, onset_method_from_string);
    v.nested("protocol", s.protocol);
    v.nested("ipopt", s.ipopt);
  }
  void validate() const { params_validate(*this); }
};

enum class OnsetStatus { Certified, Failed };

template <int D>
struct OnsetFinderResult {
  OnsetStatus status = OnsetStatus::Failed;
  std::string reason;         // empty when certified
  Onset<D> onset;             // the certified exact onset
  double phi_estimate = NAN;  // the method's own phi before Newton (FIRE packing; Ipopt optimum)
  long iterations = 0;        // FIRE iterations, or Ipopt iterations
  // The FIRE methods' protocol-1 run (zero / empty for Ipopt): its steps, the number of
  // energy minimisations, Newton iterations from the FIRE packing handed to Newton, and that
  // packing's V/N.
  std::vector<StepRecord> steps;
  long minimisations = 0;
  int newton_iterations = 0;
  double v_estimate = NAN;
};

// The finder for protocol 1 as its params say (Finish::Fast -> FireNewton, Bisection ->
// FireBisection).
OnsetFinderParams fire_finder(const Protocol1Params& p);

template <int D>
OnsetFinderResult<D> find_onset(int N, double gamma, std::uint64_t seed, const OnsetFinderParams& p);

}  // namespace jamfam
