#include <catch2/catch.hpp>
#include <cmath>

#include "jamfam/base/errors.hpp"
#include "jamfam/base/rng.hpp"
#include "jamfam/statistics/survival.hpp"

using namespace jamfam;

namespace {
// Exponential strains to jam with rate k, censored at cap (fixed) and, if random_cap, also at
// an independent uniform strain in [0, 2 cap) (as trajectories of unequal length would be).
CensoredSample synthetic_exponential(double k, double cap, int n, std::uint64_t seed, bool random_cap) {
  Rng rng(seed);
  CensoredSample s;
  for (int i = 0; i < n; ++i) {
    const double t = -std::log1p(-rng.uniform()) / k;
    double c = cap;
    if (random_cap) c = std::min(c, 2.0 * cap * rng.uniform());
    s.t.push_back(std::min(t, c));
    s.event.push_back(t <= c);
  }
  return s;
}
}  // namespace

TEST_CASE("censored exponential fit recovers a known rate on synthetic data", "[survival]") {
  const double k = 3.0;
  for (bool random_cap : {false, true}) {
    const auto s = synthetic_exponential(k, 0.4, 4000, 11, random_cap);
    const auto f = fit_exponential_censored(s);
    REQUIRE(f.ok);
    REQUIRE(f.events < f.n);  // the sample is censored: the naive mean of event times would be biased
    // 4 standard errors: a correct estimator fails this with probability 6e-5.
    REQUIRE(std::abs(f.rate - k) < 4 * f.sigma_rate);
    REQUIRE(f.sigma_rate == Approx(k / std::sqrt(f.events)).epsilon(0.1));
    REQUIRE(f.mean == Approx(1.0 / f.rate));
    // The naive estimate (mean of the observed jamming strains) is badly biased here.
    double sum = 0;
    long d = 0;
    for (std::size_t i = 0; i < s.t.size(); ++i)
      if (s.event[i]) sum += s.t[i], ++d;
    REQUIRE(std::abs(d / sum - k) > 10 * f.sigma_rate);
    // An exponential sample passes the goodness-of-fit test (p > 1e-3: fails 1 in 1000).
    REQUIRE(f.dof >= 2);
    REQUIRE(f.p > 1e-3);
  }
}

TEST_CASE("exponential goodness of fit rejects a non-exponential law", "[survival]") {
  // Strains uniform in [0, 0.5): increasing hazard, far from exponential.
  Rng rng(5);
  CensoredSample s;
  for (int i = 0; i < 2000; ++i) {
    s.t.push_back(0.5 * rng.uniform());
    s.event.push_back(true);
  }
  const auto f = fit_exponential_censored(s);
  REQUIRE(f.ok);
  REQUIRE(f.p < 1e-6);
}

TEST_CASE("Kaplan-Meier equals the empirical survival without censoring and exp(-kt) with it", "[survival]") {
  CensoredSample s{{0.1, 0.2, 0.2, 0.4}, {true, true, true, true}};
  const auto km = kaplan_meier(s);
  REQUIRE(km.size() == 3);
  REQUIRE(km[0].survival == Approx(0.75));
  REQUIRE(km[1].survival == Approx(0.25));
  REQUIRE(km[1].events == 2);
  REQUIRE(km[2].survival == Approx(0.0).margin(1e-15));
  // Censored at 0.15: the one at risk of two left at 0.2 jams -> S halves, not quarters.
  CensoredSample c{{0.1, 0.15, 0.2, 0.3}, {true, false, true, false}};
  const auto kc = kaplan_meier(c);
  REQUIRE(kc.size() == 2);
  REQUIRE(kc[1].at_risk == 2);
  REQUIRE(kc[1].survival == Approx(0.75 * 0.5));
  // Large censored synthetic sample: KM within 4 Greenwood sigmas of exp(-k t) at every point.
  const double k = 2.0;
  const auto big = synthetic_exponential(k, 0.6, 3000, 3, true);
  int checked = 0;
  for (const auto& p : kaplan_meier(big)) {
    if (p.at_risk < 50) continue;
    REQUIRE(std::abs(p.survival - std::exp(-k * p.t)) < 4 * p.sigma + 1e-12);
    ++checked;
  }
  REQUIRE(checked > 100);
}

TEST_CASE("hazard of an exponential onset sample is its rate", "[survival]") {
  Rng rng(8);
  std::vector<double> x;
  const double k = 50.0;  // per unit phi
  for (int i = 0; i < 20000; ++i) x.push_back(0.8 - std::log1p(-rng.uniform()) / k);
  const auto h = hazard(x, 0.82, 0.01);
  REQUIRE(h.ok);
  REQUIRE(std::abs(h.h - k) < 4 * h.sigma);
  REQUIRE(!hazard(x, 0.5, 0.01).ok);  // nobody jams below 0.8
}

TEST_CASE("line fit recovers slope and intercept, weighted and unweighted", "[survival]") {
  std::vector<double> x{1, 2, 3, 4, 5}, y, s;
  for (double v : x) y.push_back(2.0 - 0.5 * v);
  auto f = fit_line(x, y);
  REQUIRE(f.ok);
  REQUIRE(f.slope == Approx(-0.5));
  REQUIRE(f.intercept == Approx(2.0));
  REQUIRE(f.sigma_slope < 1e-12);
  // Noise +-0.1 alternating: the slope error is nonzero and the estimate within it.
  for (std::size_t i = 0; i < y.size(); ++i) y[i] += (i % 2 ? 0.1 : -0.1), s.push_back(0.1);
  f = fit_line(x, y, s);
  REQUIRE(f.ok);
  REQUIRE(f.sigma_slope > 0);
  REQUIRE(std::abs(f.slope + 0.5) < 2 * f.sigma_slope);
  REQUIRE(!fit_line({1, 1}, {2, 3}).ok);
  REQUIRE_THROWS_AS(fit_line({1, 2}, {1}), InvalidArgument);
}

TEST_CASE("mean and standard deviation with their errors", "[survival]") {
  const auto m = mean_sd({1, 2, 3, 4});
  REQUIRE(m.mean == Approx(2.5));
  REQUIRE(m.sd == Approx(std::sqrt(5.0 / 3.0)));
  REQUIRE(m.sigma_sd == Approx(m.sd / std::sqrt(6.0)));
  REQUIRE_THROWS_AS(kaplan_meier(CensoredSample{{-1.0}, {true}}), InvalidArgument);
}
