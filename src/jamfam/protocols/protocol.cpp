#include "jamfam/protocols/protocol.hpp"

#include <algorithm>
#include <cmath>

#include "jamfam/base/errors.hpp"
#include "jamfam/base/rng.hpp"
#include "jamfam/geometry/model.hpp"

namespace jamfam {

std::string to_string(Finish f) { return f == Finish::Bisection ? "bisection" : "fast"; }
Finish finish_from_string(const std::string& s) {
  if (s == "bisection") return Finish::Bisection;
  if (s == "fast") return Finish::Fast;
  throw InvalidArgument("finish must be 'bisection' or 'fast', got '" + s + "'");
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
}  // namespace

template <int D>
double config_distance(const std::vector<Vec<D>>& a, const std::vector<Vec<D>>& b, const Mat<D>& F) {
  // Displacements b - a minus the affine field (F - 1) a, with their mean removed: a
  // uniform translation is a zero mode, not a distance.
  const Mat<D> G = F - Mat<D>::Identity();
  Vec<D> mean = Vec<D>::Zero();
  std::vector<Vec<D>> d(a.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    d[k] = b[k] - a[k] - G * a[k];
    mean += d[k];
  }
  mean /= static_cast<double>(a.size());
  double s = 0.0;
  for (const auto& v : d) s += (v - mean).squaredNorm();
  return std::sqrt(s);
}
template <int D>
double config_distance(const std::vector<Vec<D>>& a, const std::vector<Vec<D>>& b, double dgamma) {
  Mat<D> F = Mat<D>::Identity();
  F(0, 1) = dgamma;
  return config_distance<D>(a, b, F);
}
template double config_distance<2>(const std::vector<Vec<2>>&, const std::vector<Vec<2>>&, double);
template double config_distance<3>(const std::vector<Vec<3>>&, const std::vector<Vec<3>>&, double);
template double config_distance<2>(const std::vector<Vec<2>>&, const std::vector<Vec<2>>&, const Mat<2>&);
template double config_distance<3>(const std::vector<Vec<3>>&, const std::vector<Vec<3>>&, const Mat<3>&);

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
    if (is_failure(r.status)) {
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
      auto settled = settled_onset(res.onset, p.fire, p.skin, p.newton, p.cert, report_gamma);
      if (!settled) {
        res.certified = false;
        res.failure = "not certified: a rattler does not fit in its cage at the onset";
        return false;
      }
      res.onset = std::move(*settled);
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

#define JAMFAM_INSTANTIATE(D)                                                                   \
  template Configuration<D> random_configuration(int, double, double, std::uint64_t, double);   \
  template Protocol1Result<D> protocol1(int, double, std::uint64_t, const Protocol1Params&);    \
  template Protocol1Result<D> protocol1_from(Configuration<D>, const Protocol1Params&, double); \
  template FireResult<D> relax(Configuration<D>&, const FireParams&, double);
JAMFAM_INSTANTIATE(2)
JAMFAM_INSTANTIATE(3)
#undef JAMFAM_INSTANTIATE

}  // namespace jamfam

namespace jamfam {
nlohmann::json to_json(const FireParams& p) { return params_to_json(p); }
nlohmann::json to_json(const Protocol1Params& p) { return params_to_json(p); }
}  // namespace jamfam

namespace jamfam {

std::string to_string(Protocol2Status s) {
  switch (s) {
    case Protocol2Status::Jammed:
      return "jammed";
    case Protocol2Status::JammedByCompression:
      return "jammed-by-compression";
    case Protocol2Status::Censored:
      return "not-jammed-by-gamma-max";
    case Protocol2Status::CensoredSelfImage:
      return "not-jammed-before-self-image";
    case Protocol2Status::Failed:
      return "failed";
  }
  return "?";
}

template <int D>
void affine_shear(std::vector<Vec<D>>& x, double dgamma) {
  for (auto& xi : x) xi[0] += dgamma * xi[1];
}

std::string to_string(Deformation d) { return d == Deformation::SimpleShear ? "simple-shear" : "pure-shear"; }
Deformation deformation_from_string(const std::string& s) {
  if (s == "simple-shear") return Deformation::SimpleShear;
  if (s == "pure-shear") return Deformation::PureShear;
  throw InvalidArgument("deformation must be 'simple-shear' or 'pure-shear', got '" + s + "'");
}

namespace {
template <int D>
double strain_of(const Configuration<D>& c, Deformation d) {
  return d == Deformation::SimpleShear ? c.gamma : c.pure;
}
}  // namespace

template <int D>
Mat<D> strain_map(const Configuration<D>& c, Deformation d, double ds) {
  Mat<D> F = Mat<D>::Identity();
  if (d == Deformation::SimpleShear) {
    F(0, 1) = ds;
  } else {
    const double lam = (1.0 + c.pure + ds) / (1.0 + c.pure);
    F(0, 0) = lam, F(1, 1) = 1.0 / lam;
  }
  return F;
}
template <int D>
void apply_strain(Configuration<D>& c, Deformation d, double ds) {
  if (d == Deformation::SimpleShear) {
    affine_shear<D>(c.x, ds);  // the step tests/test_protocol2.cpp checks against the cell
    c.gamma += ds;
    return;
  }
  const Mat<D> F = strain_map(c, d, ds);
  for (auto& xi : c.x) xi = F * xi;
  c.pure += ds;
}

template <int D>
Protocol2Result<D> protocol2_shear(Configuration<D> cfg, const Protocol2Params& p) {
  p.validate();
  const auto& q = p.compression;
  const Deformation def = p.deformation;
  if (def == Deformation::PureShear && cfg.gamma != 0.0)
    throw InvalidArgument("protocol 3 (pure shear) starts from a rectangular cell (gamma = 0), got gamma = " +
                          std::to_string(cfg.gamma));
  Protocol2Result<D> res;
  const int N = cfg.N();
  const double s0 = strain_of(cfg, def);
  const double sigma_max = cfg.a * *std::max_element(cfg.shat.begin(), cfg.shat.end());
  // Relax at the current cell and a: returns V/N, or NAN on a FIRE failure.
  auto relax_at = [&](Configuration<D>& c) -> double {
    const auto r = relax(c, q.fire, q.skin);
    if (is_failure(r.status)) return NAN;
    return r.energy / N;
  };
  double v = relax_at(cfg);
  if (!std::isfinite(v)) return res.failure = "FIRE failed before shearing", res;
  if (v > q.v_low) {
    res.status = Protocol2Status::JammedByCompression;
    return res;
  }
  for (;;) {
    const double s = strain_of(cfg, def);
    if (s - s0 >= p.gamma_max - kStrainRoundOff) {
      res.status = Protocol2Status::Censored;
      return res;
    }
    const double dg = std::min(p.dgamma, s0 + p.gamma_max - s);
    // Pure shear: stop before the thin side L/(1 + e) lets the largest disk meet its own image
    // (the paper's appendix C; such runs are censored, not failed).
    if (def == Deformation::PureShear && cfg.L / (1.0 + cfg.pure + dg) <= sigma_max) {
      res.status = Protocol2Status::CensoredSelfImage;
      return res;
    }
    // Positions in the primary cell before the step: the affine move is then measured from
    // the cell's lower edge, whatever images the minimiser drifted to.
    {
      const Cell<D> cell = cfg.cell();
      for (auto& xi : cfg.x) cell.wrap(xi);
    }
    const Configuration<D> before = cfg;
    const Mat<D> F = strain_map(cfg, def, dg);
    apply_strain(cfg, def, dg);
    v = relax_at(cfg);
    if (!std::isfinite(v)) return res.failure = "FIRE failed at strain " + std::to_string(s + dg), res;
    res.shear_steps.push_back(
        {s, dg, v, config_distance(before.x, cfg.x), 0, config_distance<D>(before.x, cfg.x, F)});
    if (v < q.v_low) continue;
    // Jammed at or past the window: bisect the strain of the last step.
    Configuration<D> lo = before, hi = cfg;
    double v_hi = v;
    while (v > q.v_high || v < q.v_low) {  // until the V/N window
      if (strain_of(hi, def) - strain_of(lo, def) < p.dgamma_min) {
        // V/N jumps over the window at this strain (the trajectory falls into a basin with
        // a finite overlap): take the jammed side if it is shallow enough for Newton to find
        // its onset (as protocol 1's fast finish does), else give up.
        if (v_hi > q.fast_v_max) {
          res.gamma_j = strain_of(hi, def);  // it did jam there, but no onset can be certified
          res.failure = "V/N jumps over the window at the jamming strain (V/N = " + std::to_string(v_hi) +
                        " past it): jammed, not certified";
          return res;
        }
        cfg = hi;
        break;
      }
      Configuration<D> c = lo;
      apply_strain(c, def, 0.5 * (strain_of(hi, def) - strain_of(lo, def)));
      v = relax_at(c);
      if (!std::isfinite(v)) return res.failure = "FIRE failed in the strain bisection", res;
      if (v > q.v_high)
        hi = c, v_hi = v;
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
    auto settled = settled_onset(on, q.fire, q.skin, q.newton, q.cert);
    if (!settled) return res.failure = "a rattler does not fit in its cage at the onset", res;
    on = std::move(*settled);
  }
  res.onset = on;
  res.gamma_j = strain_of(cfg, def);
  if (!on.cert.certified) return res.failure = "not certified: " + on.cert.reason, res;
  res.status = Protocol2Status::Jammed;
  return res;
}

template <int D>
Protocol2Pass<D> protocol2_pass(int N, const std::vector<double>& phis, std::uint64_t seed,
                                const Protocol2Params& p) {
  p.validate();
  const auto& q = p.compression;
  for (std::size_t k = 0; k < phis.size(); ++k) {
    if (!(phis[k] > q.phi0 && phis[k] < 1.0))
      throw InvalidArgument("protocol2: phi must be in (phi0, 1), got " + std::to_string(phis[k]));
    if (k > 0 && !(phis[k] > phis[k - 1]))
      throw InvalidArgument("protocol2_pass: target packing fractions must be strictly increasing");
  }
  Protocol2Pass<D> pass;
  pass.at.resize(phis.size());
  Configuration<D> cfg = random_configuration<D>(N, 0.0, q.phi0, seed);
  auto failed = [](const FireResult<D>& r) { return is_failure(r.status); };
  auto fail_from = [&](std::size_t k, const std::string& why) {
    for (; k < phis.size(); ++k) pass.at[k].failure = why;
    return pass;
  };
  if (failed(relax(cfg, q.fire, q.skin))) return fail_from(0, "FIRE failed on the random start");
  // Stops phi0 + k dphi0 by multiplication (no accumulated round-off), targets inserted.
  std::size_t next_target = 0;
  double cur = q.phi0;
  for (long k = 1; next_target < phis.size(); ++k) {
    double grid = q.phi0 + static_cast<double>(k) * q.dphi0;
    // A target within round-off of a grid stop is that stop (no step of size 1e-16).
    if (next_target < phis.size() && std::abs(grid - phis[next_target]) < 1e-6 * q.dphi0)
      grid = phis[next_target];
    while (next_target < phis.size()) {
      const double stop = std::min(grid, phis[next_target]);
      if (stop <= cur) break;
      const std::vector<Vec<D>> before = cfg.x;
      cfg.a = scale_for_phi(D, cfg.shat, stop, cfg.L);
      const auto r = relax(cfg, q.fire, q.skin);
      if (failed(r)) return fail_from(next_target, "FIRE failed in the compression");
      pass.compression_steps.push_back(
          {cur, stop - cur, r.energy / N, config_distance(before, cfg.x), r.iterations});
      cur = stop;
      if (r.energy / N > q.v_low) {
        pass.phi_first_jammed = cur;
        for (std::size_t t = next_target; t < phis.size(); ++t)
          pass.at[t].status = Protocol2Status::JammedByCompression;
        return pass;
      }
      if (stop == phis[next_target]) {
        pass.at[next_target] = protocol2_shear<D>(cfg, p);
        ++next_target;
      }
      if (stop == grid) break;
    }
  }
  return pass;
}

template <int D>
Protocol2Result<D> protocol2(int N, double phi, std::uint64_t seed, const Protocol2Params& p) {
  auto pass = protocol2_pass<D>(N, {phi}, seed, p);
  Protocol2Result<D> res = std::move(pass.at[0]);
  res.compression_steps = std::move(pass.compression_steps);
  return res;
}

template <int D>
Packing<D> relaxed_packing(const Configuration<D>& start, const FireParams& fp, double skin) {
  Configuration<D> cfg = start;
  const auto r = relax(cfg, fp, skin);
  Packing<D> pk;
  pk.cfg = cfg;
  const Cell<D> cell = cfg.cell();
  for (auto& x : pk.cfg.x) cell.wrap(x);
  pk.phi = packing_fraction(D, cfg.shat, cfg.a, cfg.L);
  PairList<D> pl;
  pl.build(cell, pk.cfg.x, cfg.shat, cfg.a, 0.0);
  for (const auto& q : pair_forces(pl, pk.cfg.x, cfg.a)) pk.contacts.push_back({q.i, q.j, q.image, q.force});
  pk.stress = virial_stress(cell, pl, pk.cfg.x, cfg.a);
  const auto inv = stress_invariants<D>(pk.stress);
  pk.pressure = inv.pressure;
  pk.tau_over_p = inv.pressure > 0 ? inv.tau / inv.pressure : NAN;
  pk.cert.reason = "relaxed configuration, not an onset: forces are physical (eps/L), not normalised";
  pk.prov.protocol = "relax";
  pk.prov.method = "fire";
  pk.prov.params = to_json(fp);
  pk.extra["relax"] = {{"status", to_string(r.status)},
                       {"iterations", r.iterations},
                       {"energy_per_particle", r.energy / cfg.N()},
                       {"max_force", r.max_force}};
  return pk;
}
template Packing<2> relaxed_packing(const Configuration<2>&, const FireParams&, double);
template Packing<3> relaxed_packing(const Configuration<3>&, const FireParams&, double);

template void affine_shear<2>(std::vector<Vec<2>>&, double);
template Mat<2> strain_map(const Configuration<2>&, Deformation, double);
template Mat<3> strain_map(const Configuration<3>&, Deformation, double);
template void apply_strain(Configuration<2>&, Deformation, double);
template void apply_strain(Configuration<3>&, Deformation, double);
template void affine_shear<3>(std::vector<Vec<3>>&, double);
template Protocol2Result<2> protocol2_shear(Configuration<2>, const Protocol2Params&);
template Protocol2Result<3> protocol2_shear(Configuration<3>, const Protocol2Params&);
template Protocol2Result<2> protocol2(int, double, std::uint64_t, const Protocol2Params&);
template Protocol2Result<3> protocol2(int, double, std::uint64_t, const Protocol2Params&);
template Protocol2Pass<2> protocol2_pass(int, const std::vector<double>&, std::uint64_t,
                                         const Protocol2Params&);
template Protocol2Pass<3> protocol2_pass(int, const std::vector<double>&, std::uint64_t,
                                         const Protocol2Params&);

}  // namespace jamfam
