#include "jamfam/statistics/stats.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <set>

#include "jamfam/base/errors.hpp"

namespace jamfam {

Coverage coverage(const std::vector<long>& hits) {
  Coverage c;
  for (long h : hits) {
    if (h <= 0) continue;
    c.seeds += h;
    ++c.distinct;
    c.f1 += h == 1;
    c.f2 += h == 2;
  }
  const double f1 = static_cast<double>(c.f1), f2 = static_cast<double>(c.f2);
  c.chao1 = static_cast<double>(c.distinct) + f1 * (f1 - 1.0) / (2.0 * (f2 + 1.0));
  c.good_turing = c.seeds > 0 ? 1.0 - f1 / static_cast<double>(c.seeds) : 0.0;
  return c;
}

std::vector<long> saturation_curve(const std::vector<long>& packing_of_seed) {
  std::vector<long> out;
  out.reserve(packing_of_seed.size());
  std::set<long> seen;
  for (long p : packing_of_seed) {
    if (p >= 0) seen.insert(p);
    out.push_back(static_cast<long>(seen.size()));
  }
  return out;
}

double gamma_q(double a, double x) {
  if (!(a > 0) || !(x >= 0)) throw InvalidArgument("gamma_q: need a > 0 and x >= 0");
  if (x == 0) return 1.0;
  const double lg = std::lgamma(a);
  if (x < a + 1.0) {  // series for P(a, x)
    double sum = 1.0 / a, term = sum;
    for (int n = 1; n < 10000; ++n) {
      term *= x / (a + n);
      sum += term;
      if (std::abs(term) < std::abs(sum) * 1e-16) break;
    }
    return 1.0 - sum * std::exp(-x + a * std::log(x) - lg);
  }
  // Continued fraction for Q(a, x) (modified Lentz).
  const double tiny = 1e-300;
  double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
  for (int i = 1; i < 10000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1.0) < 1e-16) break;
  }
  return std::exp(-x + a * std::log(x) - lg) * h;
}

Chi2 chi2_homogeneity(const std::vector<std::vector<double>>& table) {
  Chi2 r;
  if (table.size() < 2) return r;
  const std::size_t C = table.front().size();
  for (const auto& row : table)
    if (row.size() != C) throw InvalidArgument("chi2_homogeneity: rows of different length");
  std::vector<double> col(C, 0.0), rowsum;
  double total = 0.0;
  for (const auto& row : table) {
    double s = 0.0;
    for (std::size_t c = 0; c < C; ++c) col[c] += row[c], s += row[c];
    rowsum.push_back(s);
    total += s;
  }
  int cols = 0, rows = 0;
  for (double v : col) cols += v > 0;
  for (double v : rowsum) rows += v > 0;
  if (cols < 2 || rows < 2 || total <= 0) return r;
  for (std::size_t i = 0; i < table.size(); ++i) {
    if (rowsum[i] <= 0) continue;
    for (std::size_t c = 0; c < C; ++c) {
      if (col[c] <= 0) continue;
      const double e = rowsum[i] * col[c] / total;
      r.stat += (table[i][c] - e) * (table[i][c] - e) / e;
    }
  }
  r.dof = (rows - 1) * (cols - 1);
  r.p = gamma_q(0.5 * r.dof, 0.5 * r.stat);
  return r;
}

std::vector<std::vector<double>> merge_sparse_columns(const std::vector<std::vector<double>>& table,
                                                      double min_total) {
  if (table.empty()) return table;
  const std::size_t R = table.size(), C = table.front().size();
  std::vector<std::vector<double>> out(R);
  std::vector<double> acc(R, 0.0);
  double acc_total = 0.0;
  for (std::size_t c = 0; c < C; ++c) {
    for (std::size_t r = 0; r < R; ++r) acc[r] += table[r][c], acc_total += table[r][c];
    if (acc_total >= min_total) {
      for (std::size_t r = 0; r < R; ++r) out[r].push_back(acc[r]), acc[r] = 0.0;
      acc_total = 0.0;
    }
  }
  if (acc_total > 0) {
    if (out.front().empty()) {
      for (std::size_t r = 0; r < R; ++r) out[r].push_back(acc[r]);
    } else {
      for (std::size_t r = 0; r < R; ++r) out[r].back() += acc[r];
    }
  }
  return out;
}

double ks_q(double lam) {
  if (!(lam >= 0)) throw InvalidArgument("ks_q: lambda must be >= 0");
  if (lam < 1.18) {
    // Small lambda: Q = 1 - (sqrt(2 pi) / lambda) sum_k exp(-(2k-1)^2 pi^2 / (8 lambda^2)),
    // the form that converges there (the alternating series below does not).
    if (lam < 1e-3) return 1.0;
    const double pi = 3.14159265358979323846, y = std::exp(-pi * pi / (8.0 * lam * lam));
    double sum = 0.0;
    for (int k = 1; k <= 20; ++k) sum += std::pow(y, (2 * k - 1) * (2 * k - 1));
    return std::clamp(1.0 - std::sqrt(2.0 * pi) / lam * sum, 0.0, 1.0);
  }
  // Q_KS(lambda) = 2 sum_{k>=1} (-1)^{k-1} exp(-2 k^2 lambda^2), fast for lambda >= 1.18.
  double sum = 0.0, sign = 1.0;
  for (int k = 1; k <= 100; ++k) {
    const double t = sign * std::exp(-2.0 * k * k * lam * lam);
    sum += t;
    if (std::abs(t) < 1e-17) break;
    sign = -sign;
  }
  return std::clamp(2.0 * sum, 0.0, 1.0);
}

KS ks_two_sample(std::vector<double> a, std::vector<double> b) {
  KS r;
  if (a.empty() || b.empty()) return r;
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  const double na = static_cast<double>(a.size()), nb = static_cast<double>(b.size());
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const double x = std::min(a[i], b[j]);
    while (i < a.size() && a[i] <= x) ++i;
    while (j < b.size() && b[j] <= x) ++j;
    r.d = std::max(r.d, std::abs(i / na - j / nb));
  }
  const double ne = na * nb / (na + nb), se = std::sqrt(ne);
  const double lam = (se + 0.12 + 0.11 / se) * r.d;
  r.p = ks_q(lam);
  return r;
}

ParabolaFit fit_parabola(const std::vector<double>& g, const std::vector<double>& phi) {
  ParabolaFit f;
  const int n = static_cast<int>(g.size());
  f.n = n;
  if (n < 4 || static_cast<int>(phi.size()) != n) return f;
  double gm = 0.0;
  for (double x : g) gm += x / n;
  double sc = 0.0;
  for (double x : g) sc = std::max(sc, std::abs(x - gm));
  if (!(sc > 0)) return f;
  // Fit in z = (gamma - gm) / sc: phi = b2 z^2 + b1 z + b0.
  Eigen::MatrixXd X(n, 3);
  Eigen::VectorXd y(n);
  for (int k = 0; k < n; ++k) {
    const double z = (g[k] - gm) / sc;
    X(k, 0) = z * z, X(k, 1) = z, X(k, 2) = 1.0, y[k] = phi[k];
  }
  const Eigen::Matrix3d XtX = X.transpose() * X;
  const Eigen::Vector3d b = XtX.ldlt().solve(X.transpose() * y);
  const Eigen::VectorXd res = y - X * b;
  f.rms = std::sqrt(res.squaredNorm() / n);
  f.max_residual = res.cwiseAbs().maxCoeff();
  const double s2 = n > 3 ? res.squaredNorm() / (n - 3) : 0.0;
  const Eigen::Matrix3d cov = s2 * XtX.inverse();
  // Back to gamma: A = b2 / sc^2, gamma0 = gm - b1 sc / (2 b2), phi0 = b0 - b1^2 / (4 b2).
  const double b2 = b[0], b1 = b[1], b0 = b[2];
  if (!(std::abs(b2) > 1e-12 * (std::abs(b0) + 1.0))) return f;
  f.A = b2 / (sc * sc);
  f.gamma0 = gm - b1 * sc / (2.0 * b2);
  f.phi0 = b0 - b1 * b1 / (4.0 * b2);
  // Gradients of (A, gamma0, phi0) with respect to (b2, b1, b0).
  const Eigen::Vector3d dA(1.0 / (sc * sc), 0.0, 0.0);
  const Eigen::Vector3d dg0(b1 * sc / (2.0 * b2 * b2), -sc / (2.0 * b2), 0.0);
  const Eigen::Vector3d dp0(b1 * b1 / (4.0 * b2 * b2), -b1 / (2.0 * b2), 1.0);
  f.sigma_A = std::sqrt(std::max(0.0, dA.dot(cov * dA)));
  f.sigma_gamma0 = std::sqrt(std::max(0.0, dg0.dot(cov * dg0)));
  f.sigma_phi0 = std::sqrt(std::max(0.0, dp0.dot(cov * dp0)));
  f.ok = std::isfinite(f.A) && std::isfinite(f.gamma0) && std::isfinite(f.phi0);
  return f;
}

std::vector<long> histogram(const std::vector<double>& v, double lo, double hi, int nbins) {
  if (!(hi > lo) || nbins < 1) throw InvalidArgument("histogram: need hi > lo and nbins >= 1");
  std::vector<long> h(nbins, 0);
  for (double x : v) {
    if (!(x >= lo && x < hi)) continue;
    const int b = std::min(nbins - 1, static_cast<int>((x - lo) / (hi - lo) * nbins));
    ++h[b];
  }
  return h;
}

}  // namespace jamfam
