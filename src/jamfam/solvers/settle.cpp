#include "jamfam/solvers/settle.hpp"

#include <algorithm>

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
  if (is_failure(r.status)) return false;
  for (int k = 0; k < net.N; ++k)
    if (net.rattler[k]) cfg.x[k] = r.x[k];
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
