// The jobs behind `jam`, `enumerate` and `shear`: one seed -> a certified packing record
// (with its provenance) or a typed failure. Pure and deterministic per seed, so results do
// not depend on threads or on the order seeds are run in.
#pragma once
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "jamfam/protocols/onset_finder.hpp"
#include "jamfam/protocols/protocol.hpp"
#include "jamfam/storage/packing.hpp"

namespace jamfam {

// The record of an exact onset with its provenance, or the reason there is none (the
// packing's canonical key cannot be computed: a NumericError, e.g. for a crystal).
template <int D>
struct Recorded {
  bool ok = false;
  std::string reason;
  Packing<D> packing;
};
template <int D>
Recorded<D> record_onset(const Onset<D>& onset, Provenance prov);

// Protocol 1 at fixed gamma by any onset finder (fast, bisection, Ipopt), recorded.
template <int D>
struct JamOutcome {
  OnsetStatus status = OnsetStatus::Failed;
  std::string reason;        // empty when certified
  Packing<D> packing;        // certified only
  OnsetFinderResult<D> run;  // what the finder did (steps, counters, its own phi estimate)
};

// What every record of a jam job states as provenance.params: the protocol-1 params (with
// `finish` as the method implies) and, for Ipopt, "ipopt". Compute it once per job.
nlohmann::json jam_provenance_params(const OnsetFinderParams& p);

// The packing from seed at gamma (random start at phi0, then the finder; records at gamma as
// given, any finite |gamma| <= 1e3). params_json: jam_provenance_params(p).
template <int D>
JamOutcome<D> jam_seed(int N, double gamma, std::uint64_t seed, const OnsetFinderParams& p,
                       const nlohmann::json& params_json);

// The record `jamfam jam` writes for a certified outcome (and the Python `jam`, byte for byte):
// the packing with extra.protocol_stats (minimisations, fire_iterations (0 for Ipopt),
// newton_iterations, phi_fire, v_per_n_fire) and, if trajectory, extra.trajectory (one row
// [phi, dphi, v_per_n, l, fire_iterations] per protocol step). r must be certified.
template <int D>
nlohmann::json jam_record(const JamOutcome<D>& r, const OnsetFinderParams& p, bool trajectory);

// The record `jamfam relax` writes for one input record: its configuration FIRE-minimised at
// its own phi and gamma (relaxed_packing, protocol.hpp; skin of Protocol1Params), keeping the
// input's provenance.seed when it states one. FormatError if rec cannot be read.
template <int D>
nlohmann::json relax_record(const nlohmann::json& rec, const FireParams& fp);

// Protocol 2 (simple shear) or 3 (pure shear, p.deformation) at target phi, recorded when it
// jams by shear. The record's extra "protocol2" holds phi_target, gamma_j and the strain steps.
template <int D>
struct ShearOutcome {
  Protocol2Status status = Protocol2Status::Failed;
  std::string reason;      // the failure's reason (Failed only)
  Packing<D> packing;      // Jammed only
  Protocol2Result<D> run;  // the protocol's result
};
// params_json: params_to_json(p), computed once per job.
template <int D>
ShearOutcome<D> shear_seed(int N, double phi, std::uint64_t seed, const Protocol2Params& p,
                           const nlohmann::json& params_json);

}  // namespace jamfam
