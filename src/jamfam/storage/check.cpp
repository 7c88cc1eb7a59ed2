#include "jamfam/storage/check.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

#include "jamfam/geometry/model.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/storage/packing.hpp"

namespace jamfam {

namespace {
std::string fmt_double(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}
// Contact identity independent of orientation: (min, max, image from min to max).
template <int D>
std::tuple<int, int, IVec<D>> canonical(const Contact<D>& c) {
  if (c.i < c.j) return {c.i, c.j, c.n};
  IVec<D> m;
  for (int d = 0; d < D; ++d) m[d] = -c.n[d];
  return {c.j, c.i, m};
}
}  // namespace

template <int D>
CheckReport check_packing(const nlohmann::json& record, const CheckTolerances& tol) {
  return check_packing_with<D>(record, rederive_params(record), tol);
}

template <int D>
CheckReport check_packing_with(const nlohmann::json& record, const RederiveParams& rp,
                               const CheckTolerances& tol) {
  const Packing<D> stored = packing_from_json<D>(record);
  const Configuration<D> cfg = configuration_from_json<D>(record);
  CheckReport rep;
  auto problem = [&](std::string s) { rep.problems.push_back(std::move(s)); };

  // What a certified record must state besides the geometry (packing-format.md): how it was
  // made, and which disks rattle (an empty list is a statement; a missing one is not).
  for (const char* field : {"provenance", "rattlers", "contacts", "certificate", "network_key"})
    if (!record.contains(field)) problem(std::string("missing field '") + field + "'");
  if (record.contains("provenance") && !record["provenance"].is_object())
    problem("field 'provenance' is not an object");
  if (record.contains("rattlers") && !record["rattlers"].is_array())
    problem("field 'rattlers' is not an array");

  const Onset<D> on = exact_onset(cfg, rp.contact(), rp.newton, rp.cert);
  rep.certified = on.cert.certified;
  if (!on.cert.certified) problem("not certified: " + on.cert.reason);
  if (!on.newton.residual_history.empty() && on.newton.residual_history.front() > tol.start_residual)
    problem(
        "positions are not an exact onset: max |g_c| = " + fmt_double(on.newton.residual_history.front()) +
        " > " + fmt_double(tol.start_residual) + " (overlapping or separated contacts)");
  {  // the 50/50 mixture with diameter ratio 1.4, small ones first (packing-format.md)
    const int N = cfg.N();
    bool mixture = N % 2 == 0;
    for (int k = 0; k < N && mixture; ++k)
      mixture = std::abs(cfg.shat[k] - (k < N / 2 ? 1.0 : kDiameterRatio)) <= kRecordTol;
    if (!mixture) problem("diameters are not the 50/50 mixture with ratio 1.4 (first N/2 small)");
  }
  const double phi = packing_fraction(D, cfg.shat, cfg.a, cfg.L);
  rep.phi = phi;
  if (std::abs(phi - stored.phi) > tol.phi)
    problem("phi: stored " + fmt_double(stored.phi) + ", from diameters " + fmt_double(phi));
  if (!stored.cert.certified) problem("the record itself says it is not certified");

  if (on.cert.n_backbone > 0 && on.newton.status == NewtonStatus::Converged) {
    Packing<D> derived = make_packing(on, Provenance{});
    rep.network_key = derived.network_key;
    if (derived.network_key != stored.network_key) problem("network_key differs from the re-derived key");
    std::vector<int> rs = stored.rattlers, rd = derived.rattlers;
    std::sort(rs.begin(), rs.end());
    if (rs != rd) problem("rattlers differ from the re-derived rattlers");
    // Contacts and forces, matched orientation-free.
    std::map<std::tuple<int, int, IVec<D>>, double> fd;
    for (const auto& c : derived.contacts) fd[canonical(c)] = c.force;
    std::set<std::tuple<int, int, IVec<D>>> stored_set;
    for (const auto& c : stored.contacts) stored_set.insert(canonical(c));
    if (stored_set.size() != stored.contacts.size()) problem("the stored contact list has duplicates");
    if (fd.size() != stored.contacts.size()) {
      problem("contact count: stored " + std::to_string(stored.contacts.size()) + ", re-derived " +
              std::to_string(fd.size()));
    } else {
      for (const auto& c : stored.contacts) {
        auto it = fd.find(canonical(c));
        if (it == fd.end()) {
          problem("stored contact (" + std::to_string(c.i) + "," + std::to_string(c.j) +
                  ") is not a contact");
          break;
        }
        if (!(std::abs(it->second - c.force) <= tol.force)) {
          problem("force of contact (" + std::to_string(c.i) + "," + std::to_string(c.j) + "): stored " +
                  fmt_double(c.force) + ", re-derived " + fmt_double(it->second));
          break;
        }
      }
    }
    // The stored certificate must say what the re-derivation says.
    const Certificate &cs = stored.cert, &cd = derived.cert;
    if (cs.n_contacts != cd.n_contacts || cs.n_backbone != cd.n_backbone || cs.isostatic != cd.isostatic ||
        cs.rank_deficit != cd.rank_deficit || cs.hyperstatic != cd.hyperstatic ||
        cs.n_self_stresses != cd.n_self_stresses)
      problem(
          "certificate counts (n_contacts, n_backbone, isostatic, rank_deficit, hyperstatic, "
          "n_self_stresses) "
          "differ from the re-derived ones");
    if (!(std::abs(cs.min_force - cd.min_force) <= tol.force)) problem("certificate.min_force differs");
    if (!(std::abs(cs.min_gap - cd.min_gap) <= tol.gap)) problem("certificate.min_gap differs");
    if (!(cs.max_residual <= rp.cert.residual_tol))
      problem("certificate.max_residual is above " + fmt_double(rp.cert.residual_tol));
    if (!((derived.stress - stored.stress).cwiseAbs().maxCoeff() <= tol.stress)) problem("stress differs");
    if (!(std::abs(derived.pressure - stored.pressure) <= tol.stress)) problem("pressure differs");
    if (!(std::abs(derived.tau_over_p - stored.tau_over_p) <= tol.stress)) problem("tau_over_p differs");
  }
  rep.ok = rep.problems.empty();
  return rep;
}

template CheckReport check_packing<2>(const nlohmann::json&, const CheckTolerances&);
template CheckReport check_packing<3>(const nlohmann::json&, const CheckTolerances&);
template CheckReport check_packing_with<2>(const nlohmann::json&, const RederiveParams&,
                                           const CheckTolerances&);
template CheckReport check_packing_with<3>(const nlohmann::json&, const RederiveParams&,
                                           const CheckTolerances&);

}  // namespace jamfam
