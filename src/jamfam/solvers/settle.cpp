#include "jamfam/solvers/settle.hpp"

#include <algorithm>
#include <cmath>

#include "jamfam/geometry/model.hpp"
#include "jamfam/geometry/pair_loops.hpp"

namespace jamfam {

template <int D>
bool settle_rattlers(Configuration<D>& cfg, const ContactNetwork<D>& net, const FireParams& fp, double skin,
                     double margin) {
  if (net.n_backbone() == net.N) return true;
  // Inflate the diameters by margin (default 1e-9) so settled rattlers keep a gap above kTouchTol.
  const double a_settle = cfg.a * (1.0 + margin);
  const Cell<D> cell = cfg.cell();
  // FIRE moves the rattlers alone. The backbone is held at the exact onset: its forces
  // would be zeroed and its velocities stay zero, so FIRE over the rattlers takes the same
  // steps (the per-particle tests still count all N), at a cost per iteration that grows
  // with the rattlers, not N (over all N this loop was ~80% of a continuation step at N = 128).
  std::vector<int> moving;
  for (int k = 0; k < net.N; ++k)
    if (net.rattler[k]) moving.push_back(k);
  std::vector<Vec<D>> full = cfg.x, grad_full, y_built;
  PairList<D> pl;
  auto rebuild = [&] {
    pl.build(cell, full, cfg.shat, a_settle, skin * small_diameter(cfg));
    // Only pairs with a rattler move; backbone-backbone pairs are exact.
    pl.erase_if([&](const ListedPair<D>& q) { return !net.rattler[q.i] && !net.rattler[q.j]; });
    y_built.clear();
    for (int k : moving) y_built.push_back(full[k]);
  };
  rebuild();
  EnergyFn<D> fn = [&](const std::vector<Vec<D>>& y, std::vector<Vec<D>>* g) {
    double d2 = 0.0;  // PairList::stale over the particles that move (a is fixed here)
    for (std::size_t k = 0; k < moving.size(); ++k) {
      full[moving[k]] = y[k];
      d2 = std::max(d2, (y[k] - y_built[k]).squaredNorm());
    }
    if (2.0 * std::sqrt(d2) >= pl.skin) rebuild();
    const double v = energy_gradient(pl, full, a_settle, g ? &grad_full : nullptr);
    if (g) {
      g->resize(moving.size());
      for (std::size_t k = 0; k < moving.size(); ++k) (*g)[k] = grad_full[moving[k]];
    }
    return v;
  };
  FireParams q = fp;
  q.energy_floor = 0.0;  // rattlers must end with no overlap at all
  std::vector<Vec<D>> y0;
  for (int k : moving) y0.push_back(cfg.x[k]);
  auto r = fire_minimise<D>(std::move(y0), fn, q, small_diameter(cfg), net.N);
  if (is_failure(r.status)) return false;
  for (std::size_t k = 0; k < moving.size(); ++k) cfg.x[moving[k]] = r.x[k];
  return r.energy == 0.0;
}

template <int D>
std::optional<Onset<D>> settled_onset(const Onset<D>& on, const FireParams& fp, double skin,
                                      const NewtonParams& np, const CertParams& cp, double report_gamma) {
  Configuration<D> exact = on.cfg;
  if (!settle_rattlers(exact, on.net, fp, skin)) return std::nullopt;
  if (std::isfinite(report_gamma)) exact.gamma = report_gamma;
  return exact_onset(exact, ContactParams{cp.gap_tol}, np, cp);
}

#define JAMFAM_INSTANTIATE(D)                                                                           \
  template bool settle_rattlers(Configuration<D>&, const ContactNetwork<D>&, const FireParams&, double, \
                                double);                                                                \
  template std::optional<Onset<D>> settled_onset(const Onset<D>&, const FireParams&, double,            \
                                                 const NewtonParams&, const CertParams&, double);
JAMFAM_INSTANTIATE(2)
JAMFAM_INSTANTIATE(3)
#undef JAMFAM_INSTANTIATE

}  // namespace jamfam
