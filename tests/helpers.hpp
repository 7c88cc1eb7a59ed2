// Shared test fixtures: small deterministic configurations and finite differences.
#pragma once
#include <functional>
#include <vector>

#include "jamfam/model.hpp"
#include "jamfam/network.hpp"
#include "jamfam/protocol.hpp"
#include "jamfam/rng.hpp"

namespace jamfam::test {

// Random positions in the cell at packing fraction phi (overlapping: a nonzero gradient).
template <int D>
Configuration<D> random_cfg(int N, double gamma, double phi, std::uint64_t seed) {
  return random_configuration<D>(N, gamma, phi, seed);
}

// Energy over a freshly built exact pair list (skin 0).
template <int D>
double energy_of(const Configuration<D>& c, std::vector<Vec<D>>* grad = nullptr) {
  PairList<D> pl;
  pl.build(c.cell(), c.x, c.shat, c.a, 0.0);
  return energy_gradient(pl, c.x, c.a, grad);
}

// Central difference step: errors ~ h^2 V''' ~ 1e-12, round-off ~ eps V / h ~ 1e-11.
inline constexpr double kFdStep = 1e-6;
inline constexpr double kFdTol = 1e-7;  // relative to the largest entry compared

}  // namespace jamfam::test

namespace jamfam::test {
// A certified protocol-1 packing (exact onset) for tests that need one.
template <int D = 2>
Onset<D> certified_onset(int N, double gamma, std::uint64_t seed, Finish finish = Finish::Fast) {
  Protocol1Params p;
  p.finish = finish;
  auto r = protocol1<D>(N, gamma, seed, p);
  if (!r.certified) throw std::runtime_error("fixture: seed did not certify: " + r.failure);
  return r.onset;
}
}  // namespace jamfam::test
