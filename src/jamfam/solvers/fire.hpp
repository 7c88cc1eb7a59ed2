// FIRE energy minimiser as a state plus a step (after JAX-MD's minimize.py).
//
// Variant: FIRE 2.0 (Guenole et al., Comput. Mater. Sci. 175, 109584 (2020), Algorithm 2):
// semi-implicit Euler integration, velocity mixing v <- (1-alpha) v + alpha |v| F/|F|,
// and on an uphill step (P = F.v <= 0) a half step back x -= dt v / 2, v = 0, dt *= f_dec,
// alpha = alpha_start. Mass 1 for every particle.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "jamfam/base/params.hpp"
#include "jamfam/geometry/cell.hpp"

namespace jamfam {

// Parameters of FIRE 2.0. Times are in units of t0 = sqrt(m sigma_S^2 / eps) where sigma_S
// is the small diameter (the caller passes t0, see fire_minimise); forces in eps/L.
// dt: the harmonic contact frequency is ~ 1/sigma and a disk with z contacts has
// omega_max ~ 3/sigma_S, so semi-implicit Euler is stable below dt ~ 0.7 t0. Measured
// (bench/, N = 32 protocol 1): dt_max = 1.0 t0 (Bitzek's 10 x 0.1) makes FIRE thrash and
// costs 7x more than dt_max = 0.5 t0; starting at dt_max is fastest, so dt_start = dt_max.
struct FireParams {
  double dt_start = 0.5;     // initial step, in t0
  double dt_max = 0.5;       // cap on the adaptive step, in t0
  double dt_min = 0.01;      // 0.02 dt_start (FIRE 2.0)
  int n_delay = 5;           // N_min: uphill-free steps before dt may grow (Bitzek: 5)
  double f_inc = 1.1;        // dt growth factor
  double f_dec = 0.5;        // dt shrink factor on an uphill step
  double alpha_start = 0.1;  // initial mixing
  double f_alpha = 0.99;     // mixing decay
  long max_iterations = 2'000'000;
  // Converged when the forces are negligible on the scale of the contact forces present,
  //   max_i |F_i| <= max(f_tol, f_tol_rel * sqrt(V/N) / sigma_S),
  // (sqrt(V/N) / sigma_S is the rms contact force when Nc ~ D N: 1e-6 relative precision),
  // AND the kinetic energy is negligible, K/N <= max(k_tol, k_tol_rel * V/N) (K = sum v^2/2);
  double f_tol = 1e-14;
  double f_tol_rel = 1e-6;
  double k_tol = 1e-30;
  double k_tol_rel = 1e-12;
  // ... or when V/N <= energy_floor: V >= 0 and FIRE descends, so the minimum is then
  // below energy_floor: an unjammed state for protocol 1 (energy_floor << its v_low = 1e-16).
  double energy_floor = 1e-20;

  // The one field list (params.hpp): validation, JSON (provenance) and reading back.
  static constexpr const char* kName = "FireParams";
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v.note("variant", "FIRE 2.0 (Guenole 2020), semi-implicit Euler, half step back");
    v.num("dt_start", s.dt_start, gt(0));
    v.num("dt_max", s.dt_max, gt(0));
    v.num("dt_min", s.dt_min, gt(0));
    v.note("time_unit", "sqrt(m sigma_S^2 / eps)");
    v.integer("n_delay", s.n_delay, ge(0));
    v.num("f_inc", s.f_inc, gt(1));
    v.num("f_dec", s.f_dec, open(0, 1));
    v.num("alpha_start", s.alpha_start, open(0, 1));
    v.num("f_alpha", s.f_alpha, open_closed(0, 1));
    v.integer("max_iterations", s.max_iterations, ge(1));
    v.num("f_tol", s.f_tol, gt(0));
    v.num("f_tol_rel", s.f_tol_rel, ge(0));
    v.num("k_tol", s.k_tol, gt(0));
    v.num("k_tol_rel", s.k_tol_rel, ge(0));
    v.num("energy_floor", s.energy_floor, ge(0));
  }
  void relations(const Require& need) const {
    need(dt_max >= dt_start, "dt_max must be >= dt_start");
    need(dt_min <= dt_start, "dt_min must be in (0, dt_start]");
  }
  void validate() const { params_validate(*this); }  // throws InvalidArgument naming the bad field
};

enum class FireStatus { Converged, EnergyFloor, MaxIterations, NonFinite };
std::string to_string(FireStatus s);
// A minimisation that did not reach a minimum (the cap, or non-finite numbers).
inline bool is_failure(FireStatus s) { return s == FireStatus::MaxIterations || s == FireStatus::NonFinite; }

template <int D>
struct FireState {
  std::vector<Vec<D>> x, v, f;  // positions, velocities, forces (-grad V)
  double energy = 0.0;
  double max_force = 0.0;                  // max_i |F_i| at x
  double f2 = 0.0, power = 0.0, v2 = 0.0;  // sum |F|^2, F.v, sum |v|^2 at x (for the next step)
  double dt = 0.0, alpha = 0.0;
  int n_positive = 0;
  long iterations = 0;
};

// Energy callback: returns V(x) and writes grad V into *grad.
template <int D>
using EnergyFn = std::function<double(const std::vector<Vec<D>>& x, std::vector<Vec<D>>* grad)>;

template <int D>
FireState<D> fire_init(std::vector<Vec<D>> x, const EnergyFn<D>& fn, const FireParams& p, double t0);
// One FIRE 2.0 step; updates s in place.
template <int D>
void fire_step(FireState<D>& s, const EnergyFn<D>& fn, const FireParams& p, double t0);

template <int D>
struct FireResult {
  FireStatus status;
  std::vector<Vec<D>> x;
  double energy;
  double max_force;
  long iterations;
};

// Minimise from x until a convergence rule of FireParams holds. The per-particle tests
// (energy_floor, f_tol_rel, k_tol) divide by n_count particles, x.size() if n_count is 0: a
// caller that moves a subset of a system (settle_rattlers) passes the system's size.
template <int D>
FireResult<D> fire_minimise(std::vector<Vec<D>> x, const EnergyFn<D>& fn, const FireParams& p, double t0,
                            double n_count = 0.0);

}  // namespace jamfam
