#include "trace.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <set>

#include "family_store.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/statistics/stats.hpp"
#include "jamfam/storage/packing.hpp"

namespace jamfam {

namespace {
// The full continuation params (lu included) as each family row's provenance.
nlohmann::json continuation_json(const ContinuationParams& p) { return params_to_json(p); }
// A plain record of an end configuration (not an isostatic onset: no certificate).
template <int D>
std::string end_record(const Configuration<D>& c0, EndType e, const std::string& detail) {
  Configuration<D> c = c0;
  const Cell<D> cell = c.cell();
  for (auto& x : c.x) cell.wrap(x);
  nlohmann::json j;
  j["format"] = kPackingFormat;
  j["dim"] = D;
  j["N"] = c.N();
  j["L"] = c.L;
  j["gamma"] = c.gamma;
  j["phi"] = packing_fraction(D, c.shat, c.a, c.L);
  nlohmann::json d = nlohmann::json::array(), x = nlohmann::json::array();
  for (double s : c.shat) d.push_back(c.a * s);
  for (const auto& v : c.x) {
    nlohmann::json p = nlohmann::json::array();
    for (int k = 0; k < D; ++k) p.push_back(v[k]);
    x.push_back(p);
  }
  j["diameters"] = d;
  j["positions"] = x;
  j["family_end"] = {{"type", to_string(e)}, {"detail", detail}};
  return j.dump();
}
}  // namespace

template <int D>
FamilyRecord trace_family(const Configuration<D>& start, const ContinuationParams& p,
                          const RederiveParams& rp) {
  const auto on = exact_onset(start, rp.contact(), rp.newton, rp.cert);
  if (!on.cert.certified)
    throw InvalidArgument("trace_family: the start is not certified: " + on.cert.reason);
  const Branch<D> lo = trace_branch(on.cfg, on.net, -1, p);
  const Branch<D> hi = trace_branch(on.cfg, on.net, +1, p);
  FamilyRecord f;
  f.network_key = network_key(on.net, on.cfg.shat, on.cfg.gamma);
  for (auto it = lo.points.rbegin(); it != lo.points.rend(); ++it)
    f.points.push_back(
        {it->gamma, it->phi, it->dphi_dgamma, it->sxy_over_p, it->tau_over_p, it->min_force, it->min_gap});
  for (std::size_t k = 1; k < hi.points.size(); ++k) {
    const auto& q = hi.points[k];
    f.points.push_back({q.gamma, q.phi, q.dphi_dgamma, q.sxy_over_p, q.tau_over_p, q.min_force, q.min_gap});
  }
  f.gamma_min = f.points.front().gamma;
  f.gamma_max = f.points.back().gamma;
  f.phi_min = INFINITY, f.phi_max = -INFINITY;
  std::vector<double> gs, ps;
  for (const auto& q : f.points) {
    f.phi_min = std::min(f.phi_min, q.phi), f.phi_max = std::max(f.phi_max, q.phi);
    gs.push_back(q.gamma), ps.push_back(q.phi);
  }
  f.end_low = to_string(lo.end), f.end_high = to_string(hi.end);
  f.detail_low = lo.end_detail, f.detail_high = hi.end_detail;
  f.end_low_record = end_record(lo.end_cfg, lo.end, lo.end_detail);
  f.end_high_record = end_record(hi.end_cfg, hi.end, hi.end_detail);
  for (const auto& l : lo.links)
    f.links.push_back({"low", lo.end_gamma, l.network_key, l.direction, l.is_self});
  for (const auto& l : hi.links)
    f.links.push_back({"high", hi.end_gamma, l.network_key, l.direction, l.is_self});
  for (const auto* b : {&lo, &hi})
    for (const auto& snap : b->stored) {
      nlohmann::json js = {{"gamma", snap.gamma}, {"a", snap.a}};
      nlohmann::json xs = nlohmann::json::array();
      for (const auto& v : snap.x) {
        nlohmann::json q = nlohmann::json::array();
        for (int k = 0; k < D; ++k) q.push_back(v[k]);
        xs.push_back(q);
      }
      js["positions"] = xs;
      f.snapshots.emplace_back(snap.gamma, js.dump());
    }
  std::sort(f.snapshots.begin(), f.snapshots.end());
  f.snapshots.erase(std::unique(f.snapshots.begin(), f.snapshots.end(),
                                [](const auto& a, const auto& b) { return a.first == b.first; }),
                    f.snapshots.end());
  const ParabolaFit fit = fit_parabola(gs, ps);
  f.fit_ok = fit.ok;
  f.A = fit.A, f.gamma0 = fit.gamma0, f.phi0 = fit.phi0, f.fit_rms = fit.rms,
  f.fit_max_residual = fit.max_residual;
  f.sigma_A = fit.sigma_A, f.sigma_gamma0 = fit.sigma_gamma0, f.sigma_phi0 = fit.sigma_phi0;
  f.params = continuation_json(p).dump();
  return f;
}

double family_phi_at(const FamilyRecord& f, double gamma) {
  const auto& P = f.points;
  if (P.empty()) return NAN;
  for (long k = static_cast<long>(std::floor(f.gamma_min - gamma)) - 1;
       k <= static_cast<long>(std::ceil(f.gamma_max - gamma)) + 1; ++k) {
    const double g = gamma + static_cast<double>(k);
    if (g < f.gamma_min - kGammaRoundOff || g > f.gamma_max + kGammaRoundOff) continue;
    auto it = std::lower_bound(P.begin(), P.end(), g,
                               [](const FamilyPointRow& q, double v) { return q.gamma < v; });
    if (it == P.end()) --it;
    if (it == P.begin()) return it->phi;
    const auto& b = *it;
    const auto& a = *(it - 1);
    const double h = b.gamma - a.gamma;
    if (!(h > 0)) return a.phi;
    const double t = std::clamp((g - a.gamma) / h, 0.0, 1.0);
    const double h00 = 2 * t * t * t - 3 * t * t + 1, h10 = t * t * t - 2 * t * t + t,
                 h01 = -2 * t * t * t + 3 * t * t, h11 = t * t * t - t * t;
    return h00 * a.phi + h10 * h * a.dphi_dgamma + h01 * b.phi + h11 * h * b.dphi_dgamma;
  }
  return NAN;
}

TraceProgress trace_catalogue(Catalogue& cat, const TraceParams& p,
                              const std::function<void(const TraceProgress&)>& report) {
  p.validate();
  const int dim = cat.dim();
  if (dim != 2 && dim != 3)
    throw InvalidArgument("trace: catalogue dim must be 2 or 3, got " + std::to_string(dim));
  const auto t0 = std::chrono::steady_clock::now();
  const auto rows = cat.packings();
  std::map<std::string, std::vector<const PackingRow*>> by_key;
  for (const auto& r : rows) by_key[r.network_key].push_back(&r);
  const auto mv = family_members(cat);
  std::set<long> members(mv.begin(), mv.end());
  {
    // Attach pass: a packing catalogued after its family was traced (a later enumerate, or
    // one that ran during the trace) is a member of that family, not the seed of a second
    // copy. Same rule as for a new family's members below: same key, phi on the curve.
    std::vector<std::pair<long, long>> attach;
    const auto fams = read_families(cat, true);
    std::map<std::string, std::vector<const FamilyRecord*>> fam_by_key;
    for (const auto& f : fams) fam_by_key[f.network_key].push_back(&f);
    for (const auto& r : rows) {
      if (members.count(r.id)) continue;
      for (const auto* f : fam_by_key[r.network_key]) {
        const double phi = family_phi_at(*f, r.gamma);
        if (std::isfinite(phi) && std::abs(phi - r.phi) <= p.member_tol) {
          attach.emplace_back(f->id, r.id);
          members.insert(r.id);
          break;
        }
      }
    }
    add_members(cat, attach);
  }
  TraceProgress pr;
  pr.seeds_total = static_cast<long>(rows.size());
  pr.seeds_done = static_cast<long>(members.size());
  for (const auto& r : rows) {
    if (members.count(r.id)) continue;
    FamilyRecord f;
    const auto j = stored_record(r, cat.path());  // a damaged catalogue stops the trace (IoError)
    try {
      const RederiveParams rp = rederive_params(j);
      f = dim == 2 ? trace_family<2>(configuration_from_json<2>(j), p.continuation, rp)
                   : trace_family<3>(configuration_from_json<3>(j), p.continuation, rp);
    } catch (const std::exception& e) {
      ++pr.failures;
      // Record the packing as its own (failed) family so a resumed run does not retry it forever.
      f = FamilyRecord{};
      f.network_key = r.network_key;
      f.gamma_min = f.gamma_max = r.gamma;
      f.phi_min = f.phi_max = r.phi;
      f.end_low = f.end_high = "trace-error";
      f.detail_low = f.detail_high = e.what();
      f.params = "{}";
    }
    if (is_failure_end(f.end_low) || is_failure_end(f.end_high))
      ++pr.failures;  // traced, stored with its failure end, and counted as a failure
    f.start_packing_id = r.id;
    f.members.push_back(r.id);
    for (const auto* q : by_key[r.network_key]) {
      if (q->id == r.id || members.count(q->id)) continue;
      const double phi = family_phi_at(f, q->gamma);
      if (std::isfinite(phi) && std::abs(phi - q->phi) <= p.member_tol) f.members.push_back(q->id);
    }
    add_family(cat, f);
    for (long m : f.members) members.insert(m);
    ++pr.families;
    pr.members += static_cast<long>(f.members.size());
    pr.seeds_done = static_cast<long>(members.size());
    pr.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    report(pr);
  }
  pr.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return pr;
}

template FamilyRecord trace_family<2>(const Configuration<2>&, const ContinuationParams&,
                                      const RederiveParams&);
template FamilyRecord trace_family<3>(const Configuration<3>&, const ContinuationParams&,
                                      const RederiveParams&);

}  // namespace jamfam
