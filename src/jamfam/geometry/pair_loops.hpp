// The pair loops over a PairList with the pair law as a type parameter (after pele's
// simple_pairwise_potential: law, distance/box policy and loop are separate types).
// model.hpp declares them with Law = HarmonicPair, the one law jamfam ships, and model.cpp
// instantiates that; a translation unit that wants another law includes this header
// (tests/test_pair_law.cpp instantiates a Hertzian law and checks it by finite differences).
//
// A Law is a stateless type with, for a pair at distance r (units of L) and contact
// distance sigma = a shat_ij, and V = 0 for r >= sigma (finite range):
//   static Derivs eval(double r, double sigma);          // {V, dV/dr, d2V/dr2}, for r < sigma
//   static Force eval_inv(double r, double inv_sigma);   // {V, (dV/dr)/r}, for r < sigma
// Energies in eps, forces in eps/L; dV/dr <= 0 for a repulsive law.
#pragma once
#include <Eigen/Sparse>
#include <type_traits>
#include <vector>

#include "jamfam/geometry/model.hpp"

namespace jamfam {

// The AVX2 twin of energy_gradient_scalar<2, HarmonicPair> (pair_kernel_avx2.cpp), bit-identical
// because it changes neither an operation nor the order of any sum: each pair's r, r^2, sqrt,
// V and (dV/dr)/r are the scalar expressions evaluated per lane without FMA (each IEEE
// operation is correctly rounded, lane by lane), V is summed in pair order, and each particle's
// gradient over its own pairs in pair order through pl.incidence. (A NaN gradient entry is NaN
// in the same places; its sign bit may differ.) Throws InvalidArgument unless
// avx2_kernel_applies(pl, x); call only where pair_kernel_available(PairKernel::Avx2).
double energy_gradient_harmonic2_avx2(const PairList<2>& pl, const std::vector<Vec<2>>& x, double a,
                                      std::vector<Vec<2>>* grad);
// Whether the kernel can evaluate this list at x: its incidence index is current (built by
// build() or erase_if(), pairs not resized since) and x has the particles the list was built for.
inline bool avx2_kernel_applies(const PairList<2>& pl, const std::vector<Vec<2>>& x) {
  return pl.indexed_pairs == pl.pairs.size() && pl.x_built.size() == x.size();
}
// Whether energy_gradient<2, HarmonicPair> runs the AVX2 kernel for this list and x.
inline bool energy_gradient_uses_avx2(const PairList<2>& pl, const std::vector<Vec<2>>& x) {
  return pair_kernel() == PairKernel::Avx2 && avx2_kernel_applies(pl, x);
}

template <int D, class Law>
double energy_gradient(const PairList<D>& pl, const std::vector<Vec<D>>& x, double a,
                       std::vector<Vec<D>>* grad) {
  if constexpr (D == 2 && std::is_same_v<Law, HarmonicPair>)
    if (energy_gradient_uses_avx2(pl, x)) return energy_gradient_harmonic2_avx2(pl, x, a, grad);
  return energy_gradient_scalar<D, Law>(pl, x, a, grad);
}

template <int D, class Law>
double energy_gradient_scalar(const PairList<D>& pl, const std::vector<Vec<D>>& x, double a,
                              std::vector<Vec<D>>* grad) {
  if (grad) grad->assign(x.size(), Vec<D>::Zero());
  const double inv_a = 1.0 / a;
  double v = 0.0;
  for (const auto& pp : pl.pairs) {
    const int i = pp.i, j = pp.j;
    const Vec<D> r = x[j] - x[i] + pp.shift;
    const double sigma = a * pp.shat_ij;
    const double r2 = r.squaredNorm();
    if (r2 >= sigma * sigma) continue;
    const double rn = std::sqrt(r2);
    const auto d = Law::eval_inv(rn, inv_a * pp.inv_shat_ij);
    v += d.v;
    if (grad && i != j) {                // a self-image pair has r independent of x
      const Vec<D> g = d.dv_over_r * r;  // dV/dx_j
      (*grad)[j] += g;
      (*grad)[i] -= g;
    }
  }
  return v;
}

template <int D, class Law>
Eigen::SparseMatrix<double> hessian(const PairList<D>& pl, const std::vector<Vec<D>>& x, double a) {
  const int n = static_cast<int>(x.size()) * D;
  std::vector<Eigen::Triplet<double>> t;
  for (const auto& pp : pl.pairs) {
    const int i = pp.i, j = pp.j;
    if (i == j) continue;
    const Vec<D> r = x[j] - x[i] + pp.shift;
    const double sigma = a * pp.shat_ij;
    const double rn = r.norm();
    if (rn >= sigma) continue;
    const auto d = Law::eval(rn, sigma);
    const Vec<D> u = r / rn;
    const Mat<D> K = d.d2v * u * u.transpose() + (d.dv / rn) * (Mat<D>::Identity() - u * u.transpose());
    for (int k = 0; k < D; ++k)
      for (int l = 0; l < D; ++l) {
        t.emplace_back(D * i + k, D * i + l, K(k, l));
        t.emplace_back(D * j + k, D * j + l, K(k, l));
        t.emplace_back(D * i + k, D * j + l, -K(k, l));
        t.emplace_back(D * j + k, D * i + l, -K(k, l));
      }
  }
  Eigen::SparseMatrix<double> H(n, n);
  H.setFromTriplets(t.begin(), t.end());
  return H;
}

template <int D, class Law>
Mat<D> virial_stress(const Cell<D>& cell, const PairList<D>& pl, const std::vector<Vec<D>>& x, double a) {
  Mat<D> s = Mat<D>::Zero();
  for (const auto& pp : pl.pairs) {
    const Vec<D> r = x[pp.j] - x[pp.i] + pp.shift;
    const double sigma = a * pp.shat_ij;
    const double rn = r.norm();
    if (rn >= sigma) continue;
    const double f = -Law::eval(rn, sigma).dv;
    s += (f / rn) * r * r.transpose();
  }
  return s / cell.volume();
}

template <int D, class Law>
std::vector<PairForce<D>> pair_forces(const PairList<D>& pl, const std::vector<Vec<D>>& x, double a) {
  std::vector<PairForce<D>> out;
  for (const auto& q : pl.pairs) {
    const Vec<D> r = x[q.j] - x[q.i] + q.shift;
    const double rn = r.norm(), sigma = a * q.shat_ij;
    if (q.i == q.j || rn >= sigma) continue;
    out.push_back({q.i, q.j, q.image, -Law::eval(rn, sigma).dv});
  }
  return out;
}

}  // namespace jamfam
