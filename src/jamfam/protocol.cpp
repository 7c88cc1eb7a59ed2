#include "jamfam/protocol.hpp"

#include <algorithm>
#include <cmath>

#include "jamfam/errors.hpp"
#include "jamfam/model.hpp"
#include "jamfam/rng.hpp"

namespace jamfam {

std::string to_string(Finish f) { return f == Finish::Bisection ? "bisection" : "fast"; }

void Protocol1Params::validate() const {
  auto need = [](bool ok, const std::string& what) {
    if (!ok) throw InvalidArgument("Protocol1Params: " + what);
  };
  need(phi0 > 0 && phi0 < 0.5, "phi0 must be in (0, 0.5), got " + std::to_string(phi0));
  need(dphi0 > 0 && dphi0 < 0.1, "dphi0 must be in (0, 0.1), got " + std::to_string(dphi0));
  need(v_low > 0 && v_high > v_low, "need 0 < v_low < v_high");
  need(dphi_min > 0 && dphi_min < dphi0, "need 0 < dphi_min < dphi0");
  need(phi_max > phi0 && phi_max < 1.0, "need phi0 < phi_max < 1");
  need(max_minimisations > 0, "max_minimisations must be > 0");
  need(skin > 0 && skin < 1.0, "skin must be in (0, 1) small diameters");
  need(fast_v_max >= v_high, "fast_v_max must be >= v_high");
  fire.validate();
  contact.validate();
  newton.validate();
  cert.validate();
}

template <int D>
Configuration<D> random_configuration(int N, double gamma, double phi0, std::uint64_t seed, double L) {
  Configuration<D> cfg;
  cfg.L = L;
  cfg.gamma = gamma;
  cfg.shat = bidisperse_shat(N);
  cfg.a = scale_for_phi(D, cfg.shat, phi0, L);
  const Cell<D> cell = cfg.cell();  // validates gamma, L
  Rng rng(seed);
  cfg.x.resize(N);
  for (auto& xi : cfg.x) {
    Vec<D> s;
    for (int k = 0; k < D; ++k) s[k] = rng.uniform();
    xi = cell.to_cartesian(s);
  }
  return cfg;
}

namespace {
template <int D>
struct Energy {
  const Configuration<D>& cfg;
  Cell<D> cell;
  double skin;
  PairList<D> pl;
  double operator()(const std::vector<Vec<D>>& x, std::vector<Vec<D>>* grad) {
    if (pl.stale(x, cfg.a)) pl.build(cell, x, cfg.shat, cfg.a, skin);
    return energy_gradient(pl, x, cfg.a, grad);
  }
};
template <int D>
double small_diameter(const Configuration<D>& cfg) {
  return cfg.a * *std::min_element(cfg.shat.begin(), cfg.shat.end());
}
template <int D>
double config_distance(const std::vector<Vec<D>>& a, const std::vector<Vec<D>>& b) {
  double s = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) s += (a[k] - b[k]).squaredNorm();
  return std::sqrt(s);
}
}  // namespace

template <int D>
bool settle_rattlers(Configuration<D>& cfg, const ContactNetwork<D>& net, const FireParams& fp, double skin,
                     double margin) {
  if (net.n_backbone() == net.N) return true;
  // Inflate the diameters by margin (default 1e-9) so settled rattlers keep a gap above kTouchTol.
  const double a_settle = cfg.a * (1.0 + margin);
  const Cell<D> cell = cfg.cell();
  PairList<D> pl;
  auto rebuild = [&](const std::vector<Vec<D>>& x) {
    pl.build(cell, x, cfg.shat, a_settle, skin * small_diameter(cfg));
    // Only pairs with a rattler move; backbone-backbone pairs are exact.
    std::erase_if(pl.pairs, [&](const ListedPair<D>& q) { return !net.rattler[q.i] && !net.rattler[q.j]; });
  };
  rebuild(cfg.x);
  EnergyFn<D> fn = [&](const std::vector<Vec<D>>& x, std::vector<Vec<D>>* g) {
    if (pl.stale(x, a_settle)) rebuild(x);
    const double v = energy_gradient(pl, x, a_settle, g);
    for (int k = 0; k < net.N; ++k)
      if (!net.rattler[k]) (*g)[k].setZero();  // the backbone is held at the exact onset
    return v;
  };
  FireParams q = fp;
  q.energy_floor = 0.0;  // rattlers must end with no overlap at all
  auto r = fire_minimise<D>(cfg.x, fn, q, small_diameter(cfg));
  if (r.status == FireStatus::MaxIterations || r.status == FireStatus::NonFinite) return false;
  for (int k = 0; k < net.N; ++k)
    if (net.rattler[k]) cfg.x[k] = r.x[k];
  return r.energy == 0.0;
}

template <int D>
FireResult<D> relax(Configuration<D>& cfg, const FireParams& fp, double skin) {
  fp.validate();
  Energy<D> e{cfg, cfg.cell(), skin * small_diameter(cfg), {}};
  EnergyFn<D> fn = [&e](const std::vector<Vec<D>>& x, std::vector<Vec<D>>* g) { return e(x, g); };
  auto r = fire_minimise<D>(cfg.x, fn, fp, small_diameter(cfg));
  cfg.x = r.x;
  return r;
}

template <int D>
Protocol1Result<D> protocol1_from(Configuration<D> cfg, const Protocol1Params& p, double report_gamma) {
  p.validate();
  Protocol1Result<D> res;
  const int N = cfg.N();
  double phi = p.phi0;
  cfg.a = scale_for_phi(D, cfg.shat, phi, cfg.L);
  // The pair-list skin is fixed in absolute units at the start (diameters only grow ~25%).
  Energy<D> energy{cfg, cfg.cell(), p.skin * small_diameter(cfg), {}};
  EnergyFn<D> fn = [&energy](const std::vector<Vec<D>>& x, std::vector<Vec<D>>* g) { return energy(x, g); };
  auto minimise = [&]() -> bool {
    auto r = fire_minimise<D>(cfg.x, fn, p.fire, small_diameter(cfg));
    ++res.minimisations;
    res.fire_iterations += r.iterations;
    cfg.x = std::move(r.x);
    res.v_fire = r.energy / N;
    if (r.status == FireStatus::MaxIterations || r.status == FireStatus::NonFinite) {
      res.failure = "FIRE " + to_string(r.status) + " at phi = " + std::to_string(phi);
      return false;
    }
    return true;
  };
  auto try_onset = [&]() -> bool {
    ++res.newton_attempts;
    res.phi_fire = phi;
    res.fire_packing = cfg;
    res.onset = exact_onset(cfg, p.contact, p.newton, p.cert);
    res.newton_first = res.onset.newton;
    if (res.onset.newton.status == NewtonStatus::Converged) {
      // Rattlers were not moved by Newton; let them find a place in their cage with the
      // backbone frozen, then re-derive everything from the exact configuration alone with
      // the touch tolerance: exactly what `jamfam check` will do with the written record.
      Configuration<D> exact = res.onset.cfg;
      if (!settle_rattlers(exact, res.onset.net, p.fire, p.skin)) {
        res.certified = false;
        res.failure = "not certified: a rattler does not fit in its cage at the onset";
        return false;
      }
      if (std::isfinite(report_gamma)) exact.gamma = report_gamma;  // same lattice, user's basis
      res.onset = exact_onset(exact, ContactParams{kTouchTol}, p.newton, p.cert);
    }
    res.certified = res.onset.cert.certified;
    res.failure = res.certified ? "" : "not certified: " + res.onset.cert.reason;
    return res.certified;
  };
  if (!minimise()) return res;
  double dphi = p.dphi0;
  int dir = +1;
  for (;;) {
    if (res.minimisations >= p.max_minimisations) {
      res.failure = "no onset after " + std::to_string(res.minimisations) + " minimisations";
      return res;
    }
    if (phi > p.phi_max) {
      res.failure = "no onset below phi_max = " + std::to_string(p.phi_max);
      return res;
    }
    const std::vector<Vec<D>> before = cfg.x;
    const double phi_before = phi;
    phi += dir * dphi;
    cfg.a = scale_for_phi(D, cfg.shat, phi, cfg.L);
    const long it0 = res.fire_iterations;
    if (!minimise()) return res;
    const double v = res.v_fire;
    res.steps.push_back(
        {phi_before, dir * dphi, v, config_distance(before, cfg.x), res.fire_iterations - it0});
    if (v >= p.v_low && v <= p.v_high) {
      try_onset();
      return res;
    }
    const bool jammed = v > p.v_high;
    if (p.finish == Finish::Fast && jammed && v <= p.fast_v_max && try_onset()) return res;
    if (jammed && dir > 0)
      dir = -1, dphi *= 0.5;
    else if (!jammed && dir < 0)
      dir = +1, dphi *= 0.5;
    if (dphi < p.dphi_min) {
      res.failure = "bisection step below dphi_min at phi = " + std::to_string(phi) +
                    " (V/N = " + std::to_string(v) + ")";
      res.certified = false;
      return res;
    }
  }
}

template <int D>
Protocol1Result<D> protocol1(int N, double gamma, std::uint64_t seed, const Protocol1Params& p) {
  p.validate();
  if (!std::isfinite(gamma) || std::abs(gamma) > kMaxAbsGamma)
    throw InvalidArgument("protocol1: gamma must be finite with |gamma| <= 1e3, got " +
                          std::to_string(gamma));
  const double gamma_r = gamma - std::floor(gamma);
  return protocol1_from(random_configuration<D>(N, gamma_r, p.phi0, seed), p, gamma);
}

#define JAMFAM_INSTANTIATE(D)                                                                           \
  template Configuration<D> random_configuration(int, double, double, std::uint64_t, double);           \
  template Protocol1Result<D> protocol1(int, double, std::uint64_t, const Protocol1Params&);            \
  template Protocol1Result<D> protocol1_from(Configuration<D>, const Protocol1Params&, double);         \
  template FireResult<D> relax(Configuration<D>&, const FireParams&, double);                           \
  template bool settle_rattlers(Configuration<D>&, const ContactNetwork<D>&, const FireParams&, double, \
                                double);
JAMFAM_INSTANTIATE(2)
JAMFAM_INSTANTIATE(3)
#undef JAMFAM_INSTANTIATE

}  // namespace jamfam

namespace jamfam {
nlohmann::json to_json(const FireParams& p) {
  return {{"variant", "FIRE 2.0 (Guenole 2020), semi-implicit Euler, half step back"},
          {"dt_start", p.dt_start},
          {"dt_max", p.dt_max},
          {"dt_min", p.dt_min},
          {"time_unit", "sqrt(m sigma_S^2 / eps)"},
          {"n_delay", p.n_delay},
          {"f_inc", p.f_inc},
          {"f_dec", p.f_dec},
          {"alpha_start", p.alpha_start},
          {"f_alpha", p.f_alpha},
          {"max_iterations", p.max_iterations},
          {"f_tol", p.f_tol},
          {"f_tol_rel", p.f_tol_rel},
          {"k_tol", p.k_tol},
          {"k_tol_rel", p.k_tol_rel},
          {"energy_floor", p.energy_floor}};
}
nlohmann::json to_json(const Protocol1Params& p) {
  return {{"phi0", p.phi0},
          {"dphi0", p.dphi0},
          {"v_low", p.v_low},
          {"v_high", p.v_high},
          {"dphi_min", p.dphi_min},
          {"phi_max", p.phi_max},
          {"max_minimisations", p.max_minimisations},
          {"skin", p.skin},
          {"finish", to_string(p.finish)},
          {"fast_v_max", p.fast_v_max},
          {"fire", to_json(p.fire)},
          {"contact", {{"gap_threshold", p.contact.gap_threshold}}},
          {"newton",
           {{"residual_tol", p.newton.residual_tol},
            {"max_iterations", p.newton.max_iterations},
            {"max_step", p.newton.max_step}}},
          {"cert",
           {{"force_tol", p.cert.force_tol},
            {"gap_tol", p.cert.gap_tol},
            {"residual_tol", p.cert.residual_tol}}}};
}
}  // namespace jamfam

namespace jamfam {

void Protocol2Params::validate() const {
  compression.validate();
  if (!(dgamma > 0 && dgamma <= 0.01)) throw InvalidArgument("Protocol2Params: dgamma must be in (0, 0.01]");
  if (!(gamma_max > 0 && gamma_max <= kMaxAbsGamma))
    throw InvalidArgument("Protocol2Params: gamma_max must be in (0, 1e3]");
  if (!(dgamma_min > 0 && dgamma_min < dgamma))
    throw InvalidArgument("Protocol2Params: need 0 < dgamma_min < dgamma");
}

std::string to_string(Protocol2Status s) {
  switch (s) {
    case Protocol2Status::Jammed:
      return "jammed";
    case Protocol2Status::JammedByCompression:
      return "jammed-by-compression";
    case Protocol2Status::Censored:
      return "not-jammed-by-gamma-max";
    case Protocol2Status::Failed:
      return "failed";
  }
  return "?";
}

template <int D>
void affine_shear(std::vector<Vec<D>>& x, double dgamma) {
  for (auto& xi : x) xi[0] += dgamma * xi[1];
}

template <int D>
Protocol2Result<D> protocol2_shear(Configuration<D> cfg, const Protocol2Params& p) {
  p.validate();
  const auto& q = p.compression;
  Protocol2Result<D> res;
  const int N = cfg.N();
  const double gamma0 = cfg.gamma;
  // Relax at (gamma, a): returns V/N, or NAN on a FIRE failure.
  auto relax_at = [&](Configuration<D>& c) -> double {
    const auto r = relax(c, q.fire, q.skin);
    if (r.status == FireStatus::MaxIterations || r.status == FireStatus::NonFinite) return NAN;
    return r.energy / N;
  };
  double v = relax_at(cfg);
  if (!std::isfinite(v)) return res.failure = "FIRE failed before shearing", res;
  if (v > q.v_low) {
    res.status = Protocol2Status::JammedByCompression;
    return res;
  }
  for (;;) {
    if (cfg.gamma - gamma0 >= p.gamma_max - 1e-15) {
      res.status = Protocol2Status::Censored;
      return res;
    }
    const Configuration<D> before = cfg;
    const double dg = std::min(p.dgamma, gamma0 + p.gamma_max - cfg.gamma);
    cfg.gamma += dg;
    affine_shear<D>(cfg.x, dg);
    v = relax_at(cfg);
    if (!std::isfinite(v)) return res.failure = "FIRE failed at gamma = " + std::to_string(cfg.gamma), res;
    res.shear_steps.push_back({before.gamma, dg, v, config_distance(before.x, cfg.x), 0});
    if (v < q.v_low) continue;
    // Jammed at or past the window: bisect the strain of the last step.
    Configuration<D> lo = before;
    double hi = cfg.gamma;
    while (v > q.v_high || v < q.v_low) {  // until the V/N window
      if (hi - lo.gamma < p.dgamma_min) return res.failure = "strain bisection below dgamma_min", res;
      const double mid = 0.5 * (lo.gamma + hi);
      Configuration<D> c = lo;
      affine_shear<D>(c.x, mid - lo.gamma);
      c.gamma = mid;
      v = relax_at(c);
      if (!std::isfinite(v)) return res.failure = "FIRE failed in the strain bisection", res;
      if (v > q.v_high)
        hi = mid;
      else if (v < q.v_low)
        lo = c;
      else
        cfg = c;
    }
    break;
  }
  // Exact onset at gamma_j (network read off the FIRE packing, Newton, rattlers placed,
  // certificate re-derived from the exact configuration as `jamfam check` would).
  auto on = exact_onset(cfg, q.contact, q.newton, q.cert);
  if (on.newton.status == NewtonStatus::Converged) {
    Configuration<D> exact = on.cfg;
    if (!settle_rattlers(exact, on.net, q.fire, q.skin))
      return res.failure = "a rattler does not fit in its cage at the onset", res;
    on = exact_onset(exact, ContactParams{kTouchTol}, q.newton, q.cert);
  }
  res.onset = on;
  res.gamma_j = cfg.gamma;
  if (!on.cert.certified) return res.failure = "not certified: " + on.cert.reason, res;
  res.status = Protocol2Status::Jammed;
  return res;
}

template <int D>
Protocol2Result<D> protocol2(int N, double phi, std::uint64_t seed, const Protocol2Params& p) {
  p.validate();
  const auto& q = p.compression;
  if (!(phi > q.phi0 && phi < 1.0))
    throw InvalidArgument("protocol2: phi must be in (phi0, 1), got " + std::to_string(phi));
  Configuration<D> cfg = random_configuration<D>(N, 0.0, q.phi0, seed);
  // Compress by protocol 1's steps to exactly phi, minimising after each.
  Protocol2Result<D> res;
  auto failed = [](const FireResult<D>& r) {
    return r.status == FireStatus::MaxIterations || r.status == FireStatus::NonFinite;
  };
  if (failed(relax(cfg, q.fire, q.skin))) return res.failure = "FIRE failed on the random start", res;
  for (double cur = q.phi0; cur < phi;) {
    const double next = std::min(phi, cur + q.dphi0);
    const std::vector<Vec<D>> before = cfg.x;
    cfg.a = scale_for_phi(D, cfg.shat, next, cfg.L);
    const auto r = relax(cfg, q.fire, q.skin);
    if (failed(r)) return res.failure = "FIRE failed in the compression", res;
    res.compression_steps.push_back(
        {cur, next - cur, r.energy / N, config_distance(before, cfg.x), r.iterations});
    if (r.energy / N > q.v_low) {
      res.status = Protocol2Status::JammedByCompression;
      return res;
    }
    cur = next;
  }
  auto sh = protocol2_shear<D>(cfg, p);
  sh.compression_steps = std::move(res.compression_steps);
  return sh;
}

template void affine_shear<2>(std::vector<Vec<2>>&, double);
template void affine_shear<3>(std::vector<Vec<3>>&, double);
template Protocol2Result<2> protocol2_shear(Configuration<2>, const Protocol2Params&);
template Protocol2Result<3> protocol2_shear(Configuration<3>, const Protocol2Params&);
template Protocol2Result<2> protocol2(int, double, std::uint64_t, const Protocol2Params&);
template Protocol2Result<3> protocol2(int, double, std::uint64_t, const Protocol2Params&);

}  // namespace jamfam
