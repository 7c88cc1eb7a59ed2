// Shared test fixtures: small deterministic configurations and finite differences.
#pragma once
#include <functional>
#include <vector>

#include "jamfam/base/rng.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/network/network.hpp"
#include "jamfam/protocols/protocol.hpp"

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

#include <Eigen/Dense>
#include <map>
#include <sstream>
#include <string>

namespace jamfam::test {
// An independent judge of a claimed exact onset, sharing nothing with the certificate but
// the cell matrix h: every image pair is enumerated by brute force, distances and force
// balance are recomputed here, and the rigidity rank comes from a dense full-pivot LU.
// Returns "" if the onset is a genuine jammed packing (isostatic, or hyperstatic and certified
// as such with Nc - rank self-stresses), else every problem found.
// Tolerances (stated once): contacts touch to 1e-12 L (Newton leaves ~1e-15); non-contacts
// are open by more than 1e-11 (kTouchTol, the certificate's own separation rule); forces at
// P = 1 are O(0.1) and balance to 1e-10; P = 1 to 1e-10.
template <int D>
std::string onset_problems(const Onset<D>& on) {
  std::ostringstream bad;
  const auto& c = on.cfg;
  const Cell<D> cell = c.cell();
  const Mat<D> h = cell.h();
  const int N = c.N();
  auto sigma = [&](int i, int j) { return c.a * 0.5 * (c.shat[i] + c.shat[j]); };
  std::map<std::tuple<int, int, IVec<D>>, double> contact_force;  // (i <= j, n) -> f
  for (const auto& ct : on.net.contacts) {
    IVec<D> n = ct.n, mn;
    for (int k = 0; k < D; ++k) mn[k] = -n[k];
    if (ct.i < ct.j || (ct.i == ct.j && n > mn))
      contact_force[{ct.i, ct.j, n}] = ct.force;
    else
      contact_force[{ct.j, ct.i, mn}] = ct.force;
  }
  if (contact_force.size() != on.net.contacts.size()) bad << "duplicate contacts; ";
  double smax = 0;
  for (double s : c.shat) smax = std::max(smax, s * c.a);
  // Image ranges wide enough for any pair within 1.5 sigma_max: y (and z) first, then x
  // shifted by the tilt of the rows.
  const int my = static_cast<int>(std::ceil(1.5 * smax / h(1, 1))) + 2;
  const int mz = D == 3 ? static_cast<int>(std::ceil(1.5 * smax / h(D - 1, D - 1))) + 2 : 0;
  const int mx = static_cast<int>(std::ceil(1.5 * smax / h(0, 0))) + 2;
  std::vector<Vec<D>> net_force(N, Vec<D>::Zero());
  Mat<D> stress = Mat<D>::Zero();
  int found = 0;
  const Mat<D> hinv = h.inverse();
  for (int i = 0; i < N; ++i)
    for (int j = i; j < N; ++j) {
      // Positions need not be wrapped: centre the search on the nearest image's index.
      const Vec<D> s0 = hinv * (c.x[j] - c.x[i]);
      IVec<D> b{};
      for (int k = 0; k < D; ++k) b[k] = -static_cast<int>(std::round(s0[k]));
      for (int nz = -mz; nz <= mz; ++nz)
        for (int ny = -my; ny <= my; ++ny) {
          const int x0 = static_cast<int>(std::round(-h(0, 1) * ny / h(0, 0)));
          for (int nx = x0 - mx; nx <= x0 + mx; ++nx) {
            IVec<D> n{};
            n[0] = b[0] + nx, n[1] = b[1] + ny;
            if constexpr (D == 3) n[2] = b[2] + nz;
            IVec<D> mn;
            for (int k = 0; k < D; ++k) mn[k] = -n[k];
            if (i == j && !(n > mn)) continue;  // each self-image pair once, never n = 0
            Vec<D> nv;
            for (int k = 0; k < D; ++k) nv[k] = n[k];
            const Vec<D> r = c.x[j] - c.x[i] + h * nv;
            const double d = r.norm(), s = sigma(i, j);
            auto it = contact_force.find({i, j, n});
            if (it == contact_force.end()) {
              if (d / s - 1.0 <= 1e-11 && d < 1.5 * s)
                bad << "pair " << i << "-" << j << " not a contact but gap " << d / s - 1 << "; ";
              continue;
            }
            ++found;
            if (std::abs(d - s) > 1e-12) bad << "contact " << i << "-" << j << " |r|-sigma " << d - s << "; ";
            const double f = it->second;
            if (!(f > 0)) bad << "contact " << i << "-" << j << " force " << f << "; ";
            net_force[j] += f * r / d;
            net_force[i] -= f * r / d;
            stress += f * (r / d) * r.transpose();
          }
        }
    }
  if (found != static_cast<int>(contact_force.size())) bad << "contacts not found among the images; ";
  int nb = 0;
  std::vector<int> col(N, -1);
  std::vector<int> z(N, 0);
  for (const auto& ct : on.net.contacts) ++z[ct.i], ++z[ct.j];
  for (int k = 0; k < N; ++k) {
    if (on.net.rattler[k]) {
      if (z[k] != 0) bad << "rattler " << k << " has contacts; ";
      continue;
    }
    if (z[k] < D + 1) bad << "backbone particle " << k << " has " << z[k] << " < D + 1 contacts; ";
    col[k] = D * nb++;
    if (net_force[k].norm() > 1e-10)
      bad << "particle " << k << " unbalanced by " << net_force[k].norm() << "; ";
  }
  const int Nc = static_cast<int>(on.net.contacts.size());
  // Isostatic: Nc = D N' - D + 1. Hyperstatic (Nc larger) is genuine only if the certificate
  // says so; its forces are then one strictly positive self-stress among several.
  const int iso = D * nb - D + 1;
  if (Nc < iso) bad << "Nc = " << Nc << " is below D N' - D + 1 = " << iso << "; ";
  if (Nc > iso && !on.cert.hyperstatic)
    bad << "Nc = " << Nc << " > " << iso << " but not certified hyperstatic; ";
  if (Nc == iso && on.cert.hyperstatic) bad << "isostatic Nc but certified hyperstatic; ";
  const double P = stress.trace() / D / std::pow(c.L, D);
  if (std::abs(P - 1.0) > 1e-10) bad << "P = " << P << "; ";
  Eigen::MatrixXd R = Eigen::MatrixXd::Zero(Nc, D * nb);
  for (int k = 0; k < Nc; ++k) {
    const auto& ct = on.net.contacts[k];
    Vec<D> nv;
    for (int q = 0; q < D; ++q) nv[q] = ct.n[q];
    const Vec<D> u = (c.x[ct.j] - c.x[ct.i] + h * nv).normalized();
    if (col[ct.i] < 0 || col[ct.j] < 0) continue;
    for (int q = 0; q < D; ++q) R(k, col[ct.j] + q) += u[q], R(k, col[ct.i] + q) -= u[q];
  }
  Eigen::FullPivLU<Eigen::MatrixXd> lu(R);
  lu.setThreshold(1e-10);
  if (lu.rank() != D * nb - D) bad << "rigidity rank " << lu.rank() << " of " << D * nb - D << "; ";
  if (Nc - lu.rank() != on.cert.n_self_stresses)
    bad << "self-stresses: Nc - rank = " << Nc - lu.rank() << ", certificate " << on.cert.n_self_stresses
        << "; ";
  double vol = 0;  // disks pi sigma^2 / 4, spheres pi sigma^3 / 6; the cell's volume is L^D
  for (double s : c.shat) vol += (D == 2 ? M_PI / 4 : M_PI / 6) * std::pow(c.a * s, D);
  const double phi = vol / std::pow(c.L, D);
  if (std::abs(phi - on.phi) > 1e-13) bad << "phi " << on.phi << " != " << phi << " from the diameters; ";
  return bad.str();
}
}  // namespace jamfam::test
