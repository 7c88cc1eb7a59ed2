#include "jamfam/storage/jobs.hpp"

#include "jamfam/base/errors.hpp"

namespace jamfam {

template <int D>
Recorded<D> record_onset(const Onset<D>& onset, Provenance prov) {
  Recorded<D> r;
  try {
    r.packing = make_packing(onset, std::move(prov));
    r.ok = true;
  } catch (const NumericError& e) {  // e.g. a crystal whose key cannot be computed
    r.reason = e.what();
  }
  return r;
}

nlohmann::json jam_provenance_params(const OnsetFinderParams& p) {
  Protocol1Params q = p.protocol;
  if (p.method != OnsetMethod::Ipopt)
    q.finish = p.method == OnsetMethod::FireBisection ? Finish::Bisection : Finish::Fast;
  nlohmann::json j = params_to_json(q);
  if (p.method == OnsetMethod::Ipopt) j["ipopt"] = params_to_json(p.ipopt);
  return j;
}

namespace {
const char* jam_method_name(OnsetMethod m) {
  switch (m) {
    case OnsetMethod::Ipopt:
      return "ipopt+newton";
    case OnsetMethod::FireBisection:
      return "fire+bisection+newton";
    case OnsetMethod::FireNewton:
      return "fire+fast+newton";
  }
  return "?";
}
}  // namespace

template <int D>
JamOutcome<D> jam_seed(int N, double gamma, std::uint64_t seed, const OnsetFinderParams& p,
                       const nlohmann::json& params_json) {
  JamOutcome<D> out;
  out.run = find_onset<D>(N, gamma, seed, p);
  if (out.run.status != OnsetStatus::Certified) {
    out.reason = out.run.reason;
    return out;
  }
  const bool nlp = p.method == OnsetMethod::Ipopt;
  auto rec = record_onset(out.run.onset, Provenance{seed, nlp ? "nlp-max-phi" : "protocol1",
                                                    jam_method_name(p.method), params_json, JAMFAM_VERSION});
  if (!rec.ok) {
    out.reason = rec.reason;
    return out;
  }
  out.status = OnsetStatus::Certified;
  out.packing = std::move(rec.packing);
  return out;
}

template <int D>
nlohmann::json jam_record(const JamOutcome<D>& r, const OnsetFinderParams& p, bool trajectory) {
  if (r.status != OnsetStatus::Certified) throw InvalidArgument("jam_record: the outcome is not certified");
  Packing<D> pk = r.packing;
  const bool fire = p.method != OnsetMethod::Ipopt;  // Ipopt's iterations are not FIRE iterations
  pk.extra["protocol_stats"] = {{"minimisations", r.run.minimisations},
                                {"fire_iterations", fire ? r.run.iterations : 0L},
                                {"newton_iterations", r.run.newton_iterations},
                                {"phi_fire", r.run.phi_estimate},
                                {"v_per_n_fire", r.run.v_estimate}};
  if (trajectory) {
    nlohmann::json steps = nlohmann::json::array();
    for (const auto& s : r.run.steps) steps.push_back({s.phi, s.dphi, s.v_per_n, s.l, s.fire_iterations});
    pk.extra["trajectory"] = {{"columns", {"phi", "dphi", "v_per_n", "l", "fire_iterations"}},
                              {"steps", steps}};
  }
  return to_json(pk);
}

template <int D>
nlohmann::json relax_record(const nlohmann::json& rec, const FireParams& fp) {
  Packing<D> pk = relaxed_packing(configuration_from_json<D>(rec), fp, Protocol1Params{}.skin);
  if (rec.contains("provenance") && rec["provenance"].is_object() && rec["provenance"].contains("seed") &&
      rec["provenance"]["seed"].is_number_unsigned())
    pk.prov.seed = rec["provenance"]["seed"].get<std::uint64_t>();
  return to_json(pk);
}

template <int D>
ShearOutcome<D> shear_seed(int N, double phi, std::uint64_t seed, const Protocol2Params& p,
                           const nlohmann::json& params_json) {
  ShearOutcome<D> out;
  out.run = protocol2<D>(N, phi, seed, p);
  out.status = out.run.status;
  if (out.status == Protocol2Status::Failed) out.reason = out.run.failure;
  if (out.status != Protocol2Status::Jammed) return out;
  const bool pure = p.deformation == Deformation::PureShear;
  auto rec =
      record_onset(out.run.onset, Provenance{seed, pure ? "protocol3" : "protocol2",
                                             "fire+shear-bisection+newton", params_json, JAMFAM_VERSION});
  if (!rec.ok) {
    out.status = Protocol2Status::Failed;
    out.reason = rec.reason;
    return out;
  }
  out.packing = std::move(rec.packing);
  nlohmann::json steps = nlohmann::json::array();
  for (const auto& st : out.run.shear_steps) steps.push_back({st.phi, st.dphi, st.v_per_n, st.l});
  out.packing.extra["protocol2"] = {
      {"phi_target", phi},
      {"gamma_j", out.run.gamma_j},
      {"shear_steps", {{"columns", {"gamma", "dgamma", "v_per_n", "l2"}}, {"steps", steps}}}};
  return out;
}

#define JAMFAM_INSTANTIATE(D)                                                               \
  template Recorded<D> record_onset(const Onset<D>&, Provenance);                           \
  template JamOutcome<D> jam_seed(int, double, std::uint64_t, const OnsetFinderParams&,     \
                                  const nlohmann::json&);                                   \
  template nlohmann::json jam_record(const JamOutcome<D>&, const OnsetFinderParams&, bool); \
  template nlohmann::json relax_record<D>(const nlohmann::json&, const FireParams&);        \
  template ShearOutcome<D> shear_seed(int, double, std::uint64_t, const Protocol2Params&,   \
                                      const nlohmann::json&);
JAMFAM_INSTANTIATE(2)
JAMFAM_INSTANTIATE(3)
#undef JAMFAM_INSTANTIATE

}  // namespace jamfam
