// Statistics of enumerations: pure functions over plain numbers (no catalogue, no I/O).
#pragma once
#include <cmath>
#include <vector>

namespace jamfam {

// Completeness of an enumeration from the hit counts of the distinct packings found.
struct Coverage {
  long seeds = 0;            // n = total hits
  long distinct = 0;         // S_obs
  long f1 = 0, f2 = 0;       // packings hit exactly once / twice
  double chao1 = 0.0;        // bias-corrected Chao1 richness: S_obs + f1 (f1 - 1) / (2 (f2 + 1))
  double good_turing = 0.0;  // sample coverage 1 - f1 / n: the hit probability of the found set
};
Coverage coverage(const std::vector<long>& hits_per_packing);

// Distinct packings found after the first k seeds, k = 1..n, given the packing index
// reached by each seed in seed order (negative: the seed failed, counts as tried).
std::vector<long> saturation_curve(const std::vector<long>& packing_of_seed);

// Regularized upper incomplete gamma function Q(a, x) = Gamma(a, x) / Gamma(a), a > 0, x >= 0
// (series for x < a + 1, Lentz continued fraction otherwise; relative accuracy ~1e-14).
double gamma_q(double a, double x);

// Chi-square test of homogeneity for a contingency table (rows: samples, e.g. gamma values;
// columns: categories, e.g. phi bins). Columns with zero total are dropped. Returns the
// statistic, the degrees of freedom (R - 1)(C - 1) and the p-value Q(dof/2, stat/2).
struct Chi2 {
  double stat = 0.0;
  int dof = 0;
  double p = 1.0;
};
Chi2 chi2_homogeneity(const std::vector<std::vector<double>>& table);

// Merge adjacent columns (left to right; a short remainder joins the last group) until
// every column total is >= min_total, so that the chi-square approximation holds
// (expected counts >= 5 per cell need min_total >= 5 x rows).
std::vector<std::vector<double>> merge_sparse_columns(const std::vector<std::vector<double>>& table,
                                                      double min_total);

// Two-sample Kolmogorov-Smirnov: D = sup |F_a - F_b| and the asymptotic p-value
// Q_KS((sqrt(ne) + 0.12 + 0.11 / sqrt(ne)) D), ne = na nb / (na + nb).
struct KS {
  double d = 0.0;
  double p = 1.0;
};
KS ks_two_sample(std::vector<double> a, std::vector<double> b);
// The Kolmogorov distribution's survival function Q_KS(lambda), accurate for every lambda
// (two series: the theta-function form below 1.18, the alternating one above).
double ks_q(double lambda);

// Least-squares parabola phi = A (gamma - gamma0)^2 + phi0 through (gamma_k, phi_k): a linear
// fit phi = c2 gamma^2 + c1 gamma + c0 (centred and scaled for conditioning), then
// A = c2, gamma0 = -c1 / (2 c2), phi0 = c0 - c1^2 / (4 c2), with standard errors from the
// residual variance and the covariance of c propagated to first order. ok = false for
// fewer than 4 points or a degenerate fit (|A| tiny: gamma0 undefined).
struct ParabolaFit {
  bool ok = false;
  double A = NAN, gamma0 = NAN, phi0 = NAN;
  double sigma_A = NAN, sigma_gamma0 = NAN, sigma_phi0 = NAN;
  double rms = NAN, max_residual = NAN;
  int n = 0;
};
ParabolaFit fit_parabola(const std::vector<double>& gamma, const std::vector<double>& phi);

// Counts of values in nbins equal bins over [lo, hi); values outside are ignored.
std::vector<long> histogram(const std::vector<double>& v, double lo, double hi, int nbins);

}  // namespace jamfam
