// Rattlers placed in their cages, and the exact onset as `jamfam check` will see it.
#pragma once
#include <algorithm>
#include <cmath>
#include <optional>

#include "jamfam/network/network.hpp"
#include "jamfam/solvers/fire.hpp"

namespace jamfam {

// The small diameter a min(shat): the length unit of FIRE's step and of the pair-list skin.
template <int D>
double small_diameter(const Configuration<D>& cfg) {
  return cfg.a * *std::min_element(cfg.shat.begin(), cfg.shat.end());
}

// Move the rattlers of cfg (FIRE with fp, pair-list skin in small diameters, backbone
// frozen) until no pair involving a rattler overlaps at diameters a (1 + margin): the margin
// (default 1e-9) keeps settled rattlers' gaps above kTouchTol. Returns false if that
// minimum has V > 0 (the rattler does not fit in its cage).
template <int D>
bool settle_rattlers(Configuration<D>& cfg, const ContactNetwork<D>& net, const FireParams& fp, double skin,
                     double margin = 1e-9);

// The onset every finisher reports (protocols 1, 2, 3 and the Ipopt NLP): from a converged
// Newton onset, the rattlers placed (settle_rattlers), gamma set to report_gamma if finite
// (the same lattice in the user's basis), then everything re-derived from the configuration
// alone with the touch rule cert.gap_tol, exactly as `jamfam check` will re-derive the
// record. nullopt if a rattler does not fit in its cage.
template <int D>
std::optional<Onset<D>> settled_onset(const Onset<D>& on, const FireParams& fp, double skin,
                                      const NewtonParams& np, const CertParams& cp,
                                      double report_gamma = NAN);

}  // namespace jamfam
