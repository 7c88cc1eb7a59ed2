// A second pair law, in the tests only: proves that no pair loop names the harmonic law.
// Hertzian repulsion V = (eps / 2.5) (1 - r/sigma)^(5/2) for r < sigma, instantiated through
// jamfam/geometry/pair_loops.hpp and checked against finite differences (gradient, Hessian, virial
// stress as -dV/dgamma / L^D, pair forces) like the harmonic law in test_model.cpp.
#include <catch2/catch.hpp>
#include <cmath>

#include "helpers.hpp"
#include "jamfam/geometry/pair_loops.hpp"

using namespace jamfam;

namespace {
struct HertzPair {
  struct Derivs {
    double v, dv, d2v;
  };
  static Derivs eval(double r, double sigma) {
    if (r >= sigma) return {0.0, 0.0, 0.0};
    const double xi = 1.0 - r / sigma;
    return {0.4 * std::pow(xi, 2.5), -std::pow(xi, 1.5) / sigma, 1.5 * std::sqrt(xi) / (sigma * sigma)};
  }
  struct Force {
    double v, dv_over_r;
  };
  static Force eval_inv(double r, double inv_sigma) {
    const double xi = 1.0 - r * inv_sigma;
    return {0.4 * std::pow(xi, 2.5), -std::pow(xi, 1.5) * inv_sigma / r};
  }
};

template <int D>
double hertz_energy(const Configuration<D>& c, std::vector<Vec<D>>* grad = nullptr) {
  PairList<D> pl;
  pl.build(c.cell(), c.x, c.shat, c.a, 0.0);
  return energy_gradient<D, HertzPair>(pl, c.x, c.a, grad);
}
}  // namespace

TEST_CASE("Hertzian law: dV/dr and d2V/dr2 match finite differences of V", "[model][fd][pair-law]") {
  const double sigma = 0.3, h = 1e-7;
  for (double r : {0.2, 0.27, 0.299}) {
    const auto d = HertzPair::eval(r, sigma);
    REQUIRE(d.v > 0);
    const double fd1 = (HertzPair::eval(r + h, sigma).v - HertzPair::eval(r - h, sigma).v) / (2 * h);
    const double fd2 = (HertzPair::eval(r + h, sigma).dv - HertzPair::eval(r - h, sigma).dv) / (2 * h);
    CAPTURE(r);
    REQUIRE(d.dv == Approx(fd1).epsilon(1e-6));
    REQUIRE(d.d2v == Approx(fd2).epsilon(1e-6));
    const auto f = HertzPair::eval_inv(r, 1.0 / sigma);
    REQUIRE(f.v == Approx(d.v).epsilon(1e-14));
    REQUIRE(f.dv_over_r == Approx(d.dv / r).epsilon(1e-14));
  }
  REQUIRE(HertzPair::eval(sigma, sigma).v == 0.0);
}

TEMPLATE_TEST_CASE_SIG("Hertzian law through the pair loops: gradient, Hessian, stress and forces vs FD",
                       "[model][fd][pair-law]", ((int D), D), 2, 3) {
  auto c = test::random_cfg<D>(8, 0.3, 0.9, 11);
  std::vector<Vec<D>> g;
  const double v = hertz_energy(c, &g);
  REQUIRE(v > 1e-3);  // overlapping: nonzero gradient
  // It is not the harmonic energy (the loops really use the law they are given).
  REQUIRE(std::abs(v - test::energy_of(c)) > 1e-3 * v);
  double gmax = 0;
  for (const auto& gi : g) gmax = std::max(gmax, gi.cwiseAbs().maxCoeff());
  REQUIRE(gmax > 1e-2);
  for (int i = 0; i < c.N(); ++i)
    for (int k = 0; k < D; ++k) {
      auto cp = c, cm = c;
      cp.x[i][k] += test::kFdStep;
      cm.x[i][k] -= test::kFdStep;
      const double fd = (hertz_energy(cp) - hertz_energy(cm)) / (2 * test::kFdStep);
      CAPTURE(i, k);
      REQUIRE(std::abs(fd - g[i][k]) <= test::kFdTol * gmax);
    }
  // Hessian: FD of the gradient over one pair list.
  PairList<D> pl;
  pl.build(c.cell(), c.x, c.shat, c.a, 0.0);
  const Eigen::MatrixXd H = Eigen::MatrixXd(hessian<D, HertzPair>(pl, c.x, c.a));
  REQUIRE(H.cwiseAbs().maxCoeff() > 0.1);
  double worst = 0;
  for (int i = 0; i < c.N(); ++i)
    for (int k = 0; k < D; ++k) {
      auto xp = c.x, xm = c.x;
      xp[i][k] += test::kFdStep;
      xm[i][k] -= test::kFdStep;
      std::vector<Vec<D>> gp, gm;
      energy_gradient<D, HertzPair>(pl, xp, c.a, &gp);
      energy_gradient<D, HertzPair>(pl, xm, c.a, &gm);
      for (int j = 0; j < c.N(); ++j)
        for (int l = 0; l < D; ++l)
          worst = std::max(worst,
                           std::abs((gp[j][l] - gm[j][l]) / (2 * test::kFdStep) - H(D * i + k, D * j + l)));
    }
  REQUIRE(worst <= test::kFdTol * H.cwiseAbs().maxCoeff());
  // Virial stress: Sigma_xy = (1/L^D) dV/dgamma at fixed affine coordinates.
  const Mat<D> S = virial_stress<D, HertzPair>(c.cell(), pl, c.x, c.a);
  auto sheared = [&](double dg) {
    auto s = c;
    s.gamma += dg;
    const Cell<D> from = c.cell(), to = s.cell();
    for (auto& x : s.x) x = to.to_cartesian(from.to_affine(x));
    return hertz_energy(s);
  };
  const double dv = (sheared(test::kFdStep) - sheared(-test::kFdStep)) / (2 * test::kFdStep);
  REQUIRE(std::abs(dv) > 1e-3);
  REQUIRE(-S(0, 1) == Approx(dv).epsilon(1e-6));  // compression positive: Sigma = -dV/dgamma
  // Pair forces: f = -dV/dr >= 0 per overlapping pair, summing to the gradient.
  std::vector<Vec<D>> from_forces(c.N(), Vec<D>::Zero());
  for (const auto& f : pair_forces<D, HertzPair>(pl, c.x, c.a)) {
    REQUIRE(f.force > 0);
    const Vec<D> r = c.x[f.j] - c.x[f.i] + c.cell().lattice(f.image);
    from_forces[f.j] -= f.force * r.normalized();  // dV/dx_j = -f r_hat
    from_forces[f.i] += f.force * r.normalized();
  }
  for (int i = 0; i < c.N(); ++i) REQUIRE((from_forces[i] - g[i]).norm() <= 1e-12 * gmax);
}
