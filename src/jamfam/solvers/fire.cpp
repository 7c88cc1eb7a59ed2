#include "jamfam/solvers/fire.hpp"

#include <algorithm>
#include <cmath>

#include "jamfam/base/errors.hpp"

namespace jamfam {

std::string to_string(FireStatus s) {
  switch (s) {
    case FireStatus::Converged:
      return "converged";
    case FireStatus::EnergyFloor:
      return "energy-floor";
    case FireStatus::MaxIterations:
      return "max-iterations";
    case FireStatus::NonFinite:
      return "non-finite";
  }
  return "?";
}

// Forces F = -grad V, and in the same pass the sums the next step needs (fewer passes over
// the arrays; with the 1/sigma multiplication in model.cpp, N = 512 went from 11.5 to 9.3 us per
// iteration: bench/bench_lammps.sh).
template <int D>
static double eval_forces(FireState<D>& s, const EnergyFn<D>& fn) {
  s.energy = fn(s.x, &s.f);
  double m = 0.0, f2 = 0.0, p = 0.0, v2 = 0.0;
  for (std::size_t k = 0; k < s.f.size(); ++k) {
    auto& g = s.f[k];
    g = -g;
    const double gg = g.squaredNorm();
    m = std::max(m, gg);
    f2 += gg;
    p += g.dot(s.v[k]);
    v2 += s.v[k].squaredNorm();
  }
  s.max_force = std::sqrt(m);
  s.f2 = f2, s.power = p, s.v2 = v2;
  return s.energy;
}
template <int D>
FireState<D> fire_init(std::vector<Vec<D>> x, const EnergyFn<D>& fn, const FireParams& p, double t0) {
  FireState<D> s;
  s.x = std::move(x);
  s.v.assign(s.x.size(), Vec<D>::Zero());
  s.dt = p.dt_start * t0;
  s.alpha = p.alpha_start;
  eval_forces(s, fn);
  return s;
}

template <int D>
void fire_step(FireState<D>& s, const EnergyFn<D>& fn, const FireParams& p, double t0) {
  const std::size_t n = s.x.size();
  const double P = s.power, v2 = s.v2;  // F.v and |v|^2 at the current point (eval_forces)
  if (v2 == 0.0) {
    // At rest (first step, or just after an uphill reset): P = 0 says nothing about the
    // landscape; neither grow nor shrink dt.
  } else if (P > 0.0) {
    if (++s.n_positive > p.n_delay) {
      s.dt = std::min(s.dt * p.f_inc, p.dt_max * t0);
      s.alpha *= p.f_alpha;
    }
  } else {
    s.n_positive = 0;
    s.dt = std::max(s.dt * p.f_dec, p.dt_min * t0);
    s.alpha = p.alpha_start;
    // FIRE 2.0: undo half of the last move, stop.
    for (std::size_t k = 0; k < n; ++k) {
      s.x[k] -= 0.5 * s.dt * s.v[k];
      s.v[k].setZero();
    }
    eval_forces(s, fn);
  }
  // Semi-implicit Euler: velocity first, mix, then position.
  double vn2 = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    s.v[k] += s.dt * s.f[k];
    vn2 += s.v[k].squaredNorm();
  }
  const double fn2 = s.f2;
  const double mix = fn2 > 0.0 ? s.alpha * std::sqrt(vn2 / fn2) : 0.0, keep = fn2 > 0.0 ? 1.0 - s.alpha : 1.0;
  for (std::size_t k = 0; k < n; ++k) {
    s.v[k] = keep * s.v[k] + mix * s.f[k];
    s.x[k] += s.dt * s.v[k];
  }
  eval_forces(s, fn);
  ++s.iterations;
}

template <int D>
FireResult<D> fire_minimise(std::vector<Vec<D>> x, const EnergyFn<D>& fn, const FireParams& p, double t0,
                            double n_count) {
  // t0 is also the small diameter sigma_S (m = eps = 1), the length of the force scale.
  for (const auto& xi : x)
    if (!xi.allFinite()) return {FireStatus::NonFinite, x, NAN, NAN, 0};
  FireState<D> s = fire_init<D>(std::move(x), fn, p, t0);
  const double n = n_count > 0.0 ? n_count : static_cast<double>(s.x.size());
  auto kinetic = [&] {
    double k = 0.0;
    for (const auto& v : s.v) k += 0.5 * v.squaredNorm();
    return k;
  };
  for (;;) {
    if (!std::isfinite(s.energy)) return {FireStatus::NonFinite, s.x, s.energy, NAN, s.iterations};
    if (s.energy / n <= p.energy_floor)
      return {FireStatus::EnergyFloor, s.x, s.energy, s.max_force, s.iterations};
    const double fm = s.max_force;
    if (!std::isfinite(fm)) return {FireStatus::NonFinite, s.x, s.energy, fm, s.iterations};
    const double vpn = s.energy / n;
    // (K is only summed once the force test passes: it is the rarer check.)
    if (fm <= std::max(p.f_tol, p.f_tol_rel * std::sqrt(vpn) / t0) &&
        kinetic() / n <= std::max(p.k_tol, p.k_tol_rel * vpn))
      return {FireStatus::Converged, s.x, s.energy, fm, s.iterations};
    if (s.iterations >= p.max_iterations) return {FireStatus::MaxIterations, s.x, s.energy, fm, s.iterations};
    fire_step(s, fn, p, t0);
  }
}

#define JAMFAM_INSTANTIATE(D)                                                                              \
  template FireState<D> fire_init(std::vector<Vec<D>>, const EnergyFn<D>&, const FireParams&, double);     \
  template void fire_step(FireState<D>&, const EnergyFn<D>&, const FireParams&, double);                   \
  template FireResult<D> fire_minimise(std::vector<Vec<D>>, const EnergyFn<D>&, const FireParams&, double, \
                                       double);
JAMFAM_INSTANTIATE(2)
JAMFAM_INSTANTIATE(3)
#undef JAMFAM_INSTANTIATE

}  // namespace jamfam
