// Statistics of the absorption model (physics.md sec. 5): survival of unjammed trajectories
// under shear with right-censoring, the exponential law M2/M1 = exp(-k gamma), hazards of the
// protocol-1 onset distribution, and the straight-line fits behind l1 = alpha l2, the
// P1 width exponent lambda and beta. Pure functions over plain numbers (no I/O).
#pragma once
#include <cmath>
#include <vector>

namespace jamfam {

// A right-censored sample: t[i] is the strain at which trajectory i jammed (event[i] = true)
// or the last strain it was seen unjammed (event[i] = false: censored, e.g. by gamma_max).
// Every t[i] must be finite and >= 0 (InvalidArgument otherwise).
struct CensoredSample {
  std::vector<double> t;
  std::vector<bool> event;
};

// Kaplan-Meier estimate of the survival S(t) = P(T > t): one point per distinct event time,
// with the number at risk just before it and Greenwood's standard error. S is 1 before the
// first event. Censored times tied with an event time count as at risk at that time.
struct KmPoint {
  double t, survival, sigma;
  long at_risk, events;
};
std::vector<KmPoint> kaplan_meier(const CensoredSample& s);

// Maximum-likelihood fit of S(t) = exp(-k t) to a right-censored sample:
// k = d / E with d = number of events and E = sum_i t_i the total exposure (strain at risk);
// sigma_k = k / sqrt(d) from the observed information; mean = 1/k (the paper's Eq. 2,
// mean strain to jam), sigma_mean = sigma_k / k^2.
// Goodness of fit: Pearson chi-square of the observed events per strain bin against
// k x (exposure in the bin), on `bins` bins whose edges are quantiles of the event times
// (fewer bins if there are fewer than 5 events per bin); dof = bins - 1; p = Q(dof/2, X^2/2).
// ok = false (rate NAN) without events; the chi-square needs >= 2 bins (else dof = 0, p = NAN).
struct ExpFit {
  bool ok = false;
  long n = 0, events = 0;
  double exposure = 0.0;
  double rate = NAN, sigma_rate = NAN;
  double mean = NAN, sigma_mean = NAN;
  double chi2 = NAN, p = NAN;
  int dof = 0;
};
ExpFit fit_exponential_censored(const CensoredSample& s, int bins = 8);

// Hazard of a sample of onsets x (all observed, e.g. protocol-1 phi_J) in the window
// [c - w/2, c + w/2): h = -ln(1 - d/n) / w with n the number of x >= c - w/2 and d those in the
// window; sigma from the delta method, sqrt(q / (n (1 - q))) / w with q = d/n. This is
// -d ln M1/d phi of the paper (M1 = number still unjammed). ok = false if n = 0, d = 0 or d = n.
struct Hazard {
  bool ok = false;
  double h = NAN, sigma = NAN;
  long at_risk = 0, events = 0;
};
Hazard hazard(const std::vector<double>& x, double centre, double width);

// Weighted least squares y = intercept + slope x. sigma_y empty: unit weights, and the
// standard errors come from the residual variance (needs >= 3 points). sigma_y given: weights
// 1/sigma^2, errors from the covariance scaled by max(1, chi2/dof) (never below the
// statistical error). ok = false for fewer than 2 points or all x equal.
struct LineFit {
  bool ok = false;
  double slope = NAN, intercept = NAN, sigma_slope = NAN, sigma_intercept = NAN;
  double chi2_per_dof = NAN;  // with sigma_y given; NAN otherwise
  double rms = NAN;
  int n = 0;
};
LineFit fit_line(const std::vector<double>& x, const std::vector<double>& y,
                 const std::vector<double>& sigma_y = {});

// Mean and sample standard deviation with their standard errors (normal approximation:
// sigma_sd = sd / sqrt(2 (n - 1))). n < 2 gives NAN for the sd.
struct MeanSd {
  long n = 0;
  double mean = NAN, sigma_mean = NAN, sd = NAN, sigma_sd = NAN;
};
MeanSd mean_sd(const std::vector<double>& x);

}  // namespace jamfam
