#include <catch2/catch.hpp>
#include <cmath>

#include "jamfam/base/rng.hpp"
#include "jamfam/statistics/stats.hpp"

using namespace jamfam;

TEST_CASE("Chao1 and Good-Turing coverage on hand-made hit counts", "[stats]") {
  // 6 packings, hits 1,1,1,2,2,5: n = 12, f1 = 3, f2 = 2.
  const Coverage c = coverage({1, 1, 1, 2, 2, 5});
  REQUIRE(c.seeds == 12);
  REQUIRE(c.distinct == 6);
  REQUIRE(c.f1 == 3);
  REQUIRE(c.f2 == 2);
  REQUIRE(c.chao1 == Approx(6.0 + 3.0 * 2.0 / (2.0 * 3.0)));  // = 7
  REQUIRE(c.good_turing == Approx(0.75));
  // Saturated (no singletons): Chao1 = S_obs, coverage 1.
  const Coverage s = coverage({4, 7, 3});
  REQUIRE(s.chao1 == 3.0);
  REQUIRE(s.good_turing == 1.0);
}

TEST_CASE("saturation curve counts distinct packings, failures count as tried", "[stats]") {
  REQUIRE(saturation_curve({0, 1, 0, -1, 2}) == std::vector<long>{1, 2, 2, 2, 3});
}

TEST_CASE("incomplete gamma Q against closed forms", "[stats]") {
  for (double x : {0.01, 0.5, 1.0, 3.0, 10.0, 40.0}) {
    REQUIRE(gamma_q(1.0, x) == Approx(std::exp(-x)).epsilon(1e-12));
    REQUIRE(gamma_q(0.5, x) == Approx(std::erfc(std::sqrt(x))).epsilon(1e-10));
    REQUIRE(gamma_q(2.0, x) == Approx((1 + x) * std::exp(-x)).epsilon(1e-12));
  }
}

TEST_CASE("chi-square homogeneity on a 2x2 table with a known answer", "[stats]") {
  // Expected 15 in every cell: chi2 = 4 * 25/15 = 20/3, dof 1, p = erfc(sqrt(10/3)).
  const Chi2 r = chi2_homogeneity({{10, 20}, {20, 10}});
  REQUIRE(r.stat == Approx(20.0 / 3.0));
  REQUIRE(r.dof == 1);
  REQUIRE(r.p == Approx(std::erfc(std::sqrt(10.0 / 3.0))).epsilon(1e-10));
  // Proportional rows: no evidence against homogeneity. Empty columns are dropped.
  const Chi2 h = chi2_homogeneity({{10, 20, 0}, {20, 40, 0}});
  REQUIRE(h.stat == Approx(0.0).margin(1e-12));
  REQUIRE(h.dof == 1);
  REQUIRE(h.p == Approx(1.0));
}

TEST_CASE("two-sample KS: identical and disjoint samples", "[stats]") {
  std::vector<double> a{0.1, 0.2, 0.3, 0.4, 0.5};
  const KS same = ks_two_sample(a, a);
  REQUIRE(same.d == 0.0);
  REQUIRE(same.p == 1.0);
  std::vector<double> lo, hi;
  for (int k = 0; k < 50; ++k) lo.push_back(k), hi.push_back(100 + k);
  const KS apart = ks_two_sample(lo, hi);
  REQUIRE(apart.d == 1.0);
  REQUIRE(apart.p < 1e-10);
}

TEST_CASE("histogram bins values on the half-open range from lo to hi", "[stats]") {
  REQUIRE(histogram({0.0, 0.1, 0.5, 0.99, 1.0, -0.1}, 0.0, 1.0, 2) == std::vector<long>{2, 2});
}

TEST_CASE("sparse columns are pooled until each column total reaches the minimum", "[stats]") {
  const auto m = merge_sparse_columns({{1, 1, 5, 0, 1}, {0, 2, 5, 1, 0}}, 4.0);
  // columns: totals 1, 3, 10, 1, 1 -> [1+3=4], [10], [1+1=2 < 4, joins the last group]
  REQUIRE(m == std::vector<std::vector<double>>{{2, 6}, {2, 6}});
}

TEST_CASE("parabola fit recovers A, gamma0, phi0 and their errors", "[stats]") {
  std::vector<double> g, phi;
  for (int k = 0; k <= 20; ++k) {
    const double x = 0.2 + 0.01 * k;
    g.push_back(x);
    phi.push_back(0.776 * (x - 0.35) * (x - 0.35) + 0.665);
  }
  auto f = fit_parabola(g, phi);
  REQUIRE(f.ok);
  REQUIRE(f.A == Approx(0.776).epsilon(1e-9));
  REQUIRE(f.gamma0 == Approx(0.35).epsilon(1e-9));
  REQUIRE(f.phi0 == Approx(0.665).epsilon(1e-12));
  REQUIRE(f.max_residual < 1e-12);
  // With noise of 1e-4 the errors are of that order, and the truth is within 4 sigma.
  Rng rng(1);
  for (auto& y : phi) y += 1e-4 * (rng.uniform() - 0.5) * std::sqrt(12.0);
  f = fit_parabola(g, phi);
  REQUIRE(f.ok);
  REQUIRE(f.sigma_phi0 > 1e-6);
  REQUIRE(f.sigma_phi0 < 1e-3);
  REQUIRE(std::abs(f.phi0 - 0.665) < 4 * f.sigma_phi0);
  REQUIRE(std::abs(f.gamma0 - 0.35) < 4 * f.sigma_gamma0);
  REQUIRE(f.rms == Approx(1e-4).epsilon(0.5));
  REQUIRE_FALSE(fit_parabola({0.1, 0.2, 0.3}, {1, 2, 3}).ok);  // too few points
}

TEST_CASE("Kolmogorov survival function on both series and their junction", "[stats]") {
  // Reference values of Q_KS (e.g. Marsaglia, Tsang & Wang 2003): Q(0.5) = 0.96394,
  // Q(1.0) = 0.26999967, Q(1.36) = 0.04946, Q(2) = 0.00067093; Q -> 1 for small lambda.
  REQUIRE(ks_q(0.5) == Approx(0.9639452).epsilon(1e-5));
  REQUIRE(ks_q(1.0) == Approx(0.2699996716).epsilon(1e-7));
  REQUIRE(ks_q(1.36) == Approx(0.0494858).epsilon(1e-4));
  REQUIRE(ks_q(2.0) == Approx(0.0006709).epsilon(1e-3));
  for (double l : {0.0011, 0.002, 0.003, 0.05, 0.2}) REQUIRE(ks_q(l) == Approx(1.0).margin(1e-9));
  REQUIRE(ks_q(1.18 - 1e-9) == Approx(ks_q(1.18 + 1e-9)).epsilon(1e-7));  // the two series agree
}
