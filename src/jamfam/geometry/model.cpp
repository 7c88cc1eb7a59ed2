#include "jamfam/geometry/model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "jamfam/base/errors.hpp"
#include "jamfam/geometry/pair_loops.hpp"

namespace jamfam {

void validate_particle_count(int N) {
  if (N < 2 || N % 2 != 0)
    throw InvalidArgument("N must be even and >= 2 for a 50/50 bidisperse mixture, got N = " +
                          std::to_string(N));
  if (N > kMaxParticles)
    throw InvalidArgument(
        "N = " + std::to_string(N) +
        " is too large: the all-images pair search supports N <= " + std::to_string(kMaxParticles));
}

std::vector<double> bidisperse_shat(int N) {
  validate_particle_count(N);
  std::vector<double> s(N, 1.0);
  for (int i = N / 2; i < N; ++i) s[i] = kDiameterRatio;
  return s;
}

double unit_ball_volume(int D) { return D == 2 ? std::numbers::pi / 4.0 : std::numbers::pi / 6.0; }

double packing_fraction(int D, const std::vector<double>& shat, double a, double L) {
  double sum = 0.0;
  for (double s : shat) sum += std::pow(a * s, D);
  return unit_ball_volume(D) * sum / std::pow(L, D);
}

double scale_for_phi(int D, const std::vector<double>& shat, double phi, double L) {
  const double phi1 = packing_fraction(D, shat, 1.0, L);
  return std::pow(phi / phi1, 1.0 / D);
}

template <int D>
void PairList<D>::build(const Cell<D>& cell, const std::vector<Vec<D>>& x, const std::vector<double>& shat,
                        double a_now, double skin_now) {
  pairs.clear();
  skin = skin_now;
  a_built = a_now;
  x_built = x;
  shat_max = *std::max_element(shat.begin(), shat.end());
  auto found = image_pairs<D>(
      cell, x, [&](int p, int q) { return a_now * pair_shat(shat, p, q) + skin_now; },
      a_now * shat_max + skin_now);
  for (const auto& p : found) {
    const double s = pair_shat(shat, p.i, p.j);
    pairs.push_back({p.i, p.j, s, 1.0 / s, cell.lattice(p.n), p.n});
  }
  index();
}

template <int D>
void PairList<D>::index() {
  incidence.clear();
  incidence_k = 0;
  indexed_pairs = static_cast<std::size_t>(-1);
  if constexpr (D == 2) {  // only the 2D kernel reads it
    const std::size_t n = pairs.size(), N = x_built.size() + x_built.size() % 2;
    std::vector<int> count(N, 0);
    for (const auto& q : pairs)
      if (q.i != q.j) ++count[static_cast<std::size_t>(q.i)], ++count[static_cast<std::size_t>(q.j)];
    for (int c : count) incidence_k = std::max(incidence_k, c);
    const int K = incidence_k, zero = static_cast<int>(4 * n);
    incidence.assign(N * static_cast<std::size_t>(K), zero);
    std::fill(count.begin(), count.end(), 0);
    for (std::size_t k = 0; k < n; ++k) {
      const auto& q = pairs[k];
      if (q.i == q.j) continue;  // a self-image pair exerts no force
      const auto i = static_cast<std::size_t>(q.i), j = static_cast<std::size_t>(q.j);
      incidence[j * K + count[j]++] = static_cast<int>(2 * k);
      incidence[i * K + count[i]++] = static_cast<int>(2 * n + 2 * k);
    }
    indexed_pairs = n;
  }
}

template <int D>
bool PairList<D>::stale(const std::vector<Vec<D>>& x, double a) const {
  if (x.size() != x_built.size()) return true;
  // Four independent running maxima: max is exact in any order, and four chains do not wait
  // on each other (this check runs at every energy evaluation: ~6% of protocol 1, perf).
  double m[4] = {0.0, 0.0, 0.0, 0.0};
  const std::size_t n = x.size();
  std::size_t k = 0;
  for (; k + 4 <= n; k += 4)
    for (int c = 0; c < 4; ++c) m[c] = std::max(m[c], (x[k + c] - x_built[k + c]).squaredNorm());
  for (; k < n; ++k) m[0] = std::max(m[0], (x[k] - x_built[k]).squaredNorm());
  const double d2 = std::max(std::max(m[0], m[1]), std::max(m[2], m[3]));
  return 2.0 * std::sqrt(d2) + std::max(0.0, a - a_built) * shat_max >= skin;
}

template <int D>
StressInvariants<D> stress_invariants(const Mat<D>& sigma) {
  const Mat<D> sym = 0.5 * (sigma + sigma.transpose());
  Eigen::SelfAdjointEigenSolver<Mat<D>> es(sym, Eigen::EigenvaluesOnly);
  const auto& ev = es.eigenvalues();  // ascending
  return {sym.trace() / D, 0.5 * (ev[D - 1] - ev[0])};
}

#define JAMFAM_INSTANTIATE(D)                                                                              \
  template struct PairList<D>;                                                                             \
  template double energy_gradient<D, HarmonicPair>(const PairList<D>&, const std::vector<Vec<D>>&, double, \
                                                   std::vector<Vec<D>>*);                                  \
  template double energy_gradient_scalar<D, HarmonicPair>(const PairList<D>&, const std::vector<Vec<D>>&,  \
                                                          double, std::vector<Vec<D>>*);                   \
  template Eigen::SparseMatrix<double> hessian<D, HarmonicPair>(const PairList<D>&,                        \
                                                                const std::vector<Vec<D>>&, double);       \
  template Mat<D> virial_stress<D, HarmonicPair>(const Cell<D>&, const PairList<D>&,                       \
                                                 const std::vector<Vec<D>>&, double);                      \
  template std::vector<PairForce<D>> pair_forces<D, HarmonicPair>(const PairList<D>&,                      \
                                                                  const std::vector<Vec<D>>&, double);     \
  template StressInvariants<D> stress_invariants(const Mat<D>&);
JAMFAM_INSTANTIATE(2)
JAMFAM_INSTANTIATE(3)
#undef JAMFAM_INSTANTIATE

}  // namespace jamfam
