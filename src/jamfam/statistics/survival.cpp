#include "jamfam/statistics/survival.hpp"

#include <algorithm>
#include <numeric>
#include <string>

#include "jamfam/base/errors.hpp"
#include "jamfam/statistics/stats.hpp"

namespace jamfam {

namespace {
void validate(const CensoredSample& s) {
  if (s.t.size() != s.event.size())
    throw InvalidArgument("CensoredSample: t and event differ in length (" + std::to_string(s.t.size()) +
                          " vs " + std::to_string(s.event.size()) + ")");
  for (double t : s.t)
    if (!(std::isfinite(t) && t >= 0.0))
      throw InvalidArgument("CensoredSample: times must be finite and >= 0, got " + std::to_string(t));
}
}  // namespace

std::vector<KmPoint> kaplan_meier(const CensoredSample& s) {
  validate(s);
  std::vector<std::size_t> order(s.t.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return s.t[a] < s.t[b]; });
  std::vector<KmPoint> out;
  double surv = 1.0, green = 0.0;
  long at_risk = static_cast<long>(order.size());
  for (std::size_t k = 0; k < order.size();) {
    const double t = s.t[order[k]];
    long d = 0, m = 0;  // events and all leaving at t
    for (; k < order.size() && s.t[order[k]] == t; ++k, ++m) d += s.event[order[k]] ? 1 : 0;
    if (d > 0) {
      surv *= 1.0 - static_cast<double>(d) / at_risk;
      if (at_risk > d) green += static_cast<double>(d) / (static_cast<double>(at_risk) * (at_risk - d));
      out.push_back({t, surv, surv * std::sqrt(green), at_risk, d});
    }
    at_risk -= m;
  }
  return out;
}

ExpFit fit_exponential_censored(const CensoredSample& s, int bins) {
  validate(s);
  if (bins < 1) throw InvalidArgument("fit_exponential_censored: bins must be >= 1");
  ExpFit f;
  f.n = static_cast<long>(s.t.size());
  std::vector<double> ev;
  for (std::size_t i = 0; i < s.t.size(); ++i) {
    f.exposure += s.t[i];
    if (s.event[i]) ev.push_back(s.t[i]);
  }
  f.events = static_cast<long>(ev.size());
  if (f.events == 0 || !(f.exposure > 0)) return f;
  f.ok = true;
  f.rate = f.events / f.exposure;
  f.sigma_rate = f.rate / std::sqrt(static_cast<double>(f.events));
  f.mean = 1.0 / f.rate;
  f.sigma_mean = f.sigma_rate / (f.rate * f.rate);
  // Bins with edges at event-time quantiles, >= 5 events each (Pearson's rule of thumb).
  std::sort(ev.begin(), ev.end());
  const int B = std::max(1, std::min<int>(bins, static_cast<int>(f.events / 5)));
  std::vector<double> edges{0.0};
  for (int b = 1; b < B; ++b) {
    const double e = ev[static_cast<std::size_t>(b) * ev.size() / B];
    if (e > edges.back()) edges.push_back(e);
  }
  edges.push_back(INFINITY);
  const int nb = static_cast<int>(edges.size()) - 1;
  if (nb < 2) return f;
  std::vector<double> obs(nb, 0.0), expo(nb, 0.0);
  for (std::size_t i = 0; i < s.t.size(); ++i) {
    for (int b = 0; b < nb; ++b) {
      if (s.t[i] <= edges[b]) break;
      expo[b] += std::min(s.t[i], edges[b + 1]) - edges[b];
    }
    if (s.event[i]) {
      const int b =
          static_cast<int>(std::upper_bound(edges.begin(), edges.end(), s.t[i]) - edges.begin()) - 1;
      obs[std::clamp(b, 0, nb - 1)] += 1.0;
    }
  }
  f.chi2 = 0.0;
  for (int b = 0; b < nb; ++b) {
    const double e = f.rate * expo[b];
    if (e > 0) f.chi2 += (obs[b] - e) * (obs[b] - e) / e;
  }
  f.dof = nb - 1;
  f.p = gamma_q(0.5 * f.dof, 0.5 * f.chi2);
  return f;
}

Hazard hazard(const std::vector<double>& x, double centre, double width) {
  if (!(width > 0 && std::isfinite(width) && std::isfinite(centre)))
    throw InvalidArgument("hazard: need a finite centre and width > 0");
  Hazard h;
  const double lo = centre - 0.5 * width, hi = centre + 0.5 * width;
  for (double v : x) {
    if (v >= lo) ++h.at_risk;
    if (v >= lo && v < hi) ++h.events;
  }
  if (h.at_risk == 0 || h.events == 0 || h.events == h.at_risk) return h;
  const double q = static_cast<double>(h.events) / h.at_risk;
  h.ok = true;
  h.h = -std::log1p(-q) / width;
  h.sigma = std::sqrt(q / (h.at_risk * (1.0 - q))) / width;
  return h;
}

LineFit fit_line(const std::vector<double>& x, const std::vector<double>& y,
                 const std::vector<double>& sigma_y) {
  if (x.size() != y.size() || (!sigma_y.empty() && sigma_y.size() != x.size()))
    throw InvalidArgument("fit_line: x, y (and sigma_y) must have equal lengths");
  LineFit f;
  f.n = static_cast<int>(x.size());
  if (f.n < 2) return f;
  const bool weighted = !sigma_y.empty();
  double sw = 0, sx = 0, sy = 0;
  for (int i = 0; i < f.n; ++i) {
    const double w = weighted ? 1.0 / (sigma_y[i] * sigma_y[i]) : 1.0;
    if (!(std::isfinite(w) && w > 0)) throw InvalidArgument("fit_line: sigma_y must be finite and > 0");
    sw += w, sx += w * x[i], sy += w * y[i];
  }
  const double xm = sx / sw, ym = sy / sw;
  double sxx = 0, sxy = 0;
  for (int i = 0; i < f.n; ++i) {
    const double w = weighted ? 1.0 / (sigma_y[i] * sigma_y[i]) : 1.0;
    sxx += w * (x[i] - xm) * (x[i] - xm), sxy += w * (x[i] - xm) * (y[i] - ym);
  }
  if (!(sxx > 0)) return f;
  f.ok = true;
  f.slope = sxy / sxx;
  f.intercept = ym - f.slope * xm;
  double ss = 0, chi2 = 0;
  for (int i = 0; i < f.n; ++i) {
    const double r = y[i] - f.intercept - f.slope * x[i];
    ss += r * r;
    if (weighted) chi2 += r * r / (sigma_y[i] * sigma_y[i]);
  }
  f.rms = std::sqrt(ss / f.n);
  const int dof = f.n - 2;
  double scale;  // variance factor of the covariance (X^T W X)^-1
  if (weighted) {
    f.chi2_per_dof = dof > 0 ? chi2 / dof : NAN;
    scale = dof > 0 ? std::max(1.0, f.chi2_per_dof) : 1.0;
  } else {
    scale = dof > 0 ? ss / dof : NAN;
  }
  f.sigma_slope = std::sqrt(scale / sxx);
  f.sigma_intercept = std::sqrt(scale * (1.0 / sw + xm * xm / sxx));
  return f;
}

MeanSd mean_sd(const std::vector<double>& x) {
  MeanSd m;
  m.n = static_cast<long>(x.size());
  if (m.n == 0) return m;
  double s = 0;
  for (double v : x) s += v;
  m.mean = s / m.n;
  if (m.n < 2) return m;
  double ss = 0;
  for (double v : x) ss += (v - m.mean) * (v - m.mean);
  m.sd = std::sqrt(ss / (m.n - 1));
  m.sigma_mean = m.sd / std::sqrt(static_cast<double>(m.n));
  m.sigma_sd = m.sd / std::sqrt(2.0 * (m.n - 1));
  return m;
}

}  // namespace jamfam
