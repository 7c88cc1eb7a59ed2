#include "jamfam/network/self_stress.hpp"

#include <algorithm>
#include <cmath>

#include "jamfam/base/errors.hpp"

namespace jamfam {

namespace {
// Barrier schedule and stopping rules, relative to f_mean (the scale of the forces):
// mu from f_mean down to kMuEnd f_mean, tenfold (the LP gap is at most Nc mu); a Newton
// solve at fixed mu stops when half the squared Newton decrement (dimensionless: the
// objective is scaled by 1/mu) is below kDecrement, or after kMaxNewton iterations.
constexpr double kMuEnd = 1e-14;
constexpr double kDecrement = 1e-14;
constexpr int kMaxNewton = 100;
constexpr int kMaxHalvings = 60;

// Minimises a self-concordant barrier by damped Newton: F(z) is +inf outside the domain.
// grad_hess fills the gradient and Hessian at z. Returns the final z.
template <class F, class GH>
Eigen::VectorXd damped_newton(Eigen::VectorXd z, const F& value, const GH& grad_hess, double tol) {
  Eigen::VectorXd g;
  Eigen::MatrixXd H;
  for (int it = 0; it < kMaxNewton; ++it) {
    grad_hess(z, g, H);
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(H);
    if (ldlt.info() != Eigen::Success) break;
    const Eigen::VectorXd dz = -ldlt.solve(g);
    const double lambda2 = -g.dot(dz);
    if (!std::isfinite(lambda2) || 0.5 * lambda2 < tol) break;
    const double f0 = value(z);
    double step = 1.0;
    int h = 0;
    // Stay in the domain and decrease (Armijo with 1/4 of the predicted decrease).
    while (h < kMaxHalvings && !(value(z + step * dz) <= f0 - 0.25 * step * lambda2)) step *= 0.5, ++h;
    if (h == kMaxHalvings) break;
    z += step * dz;
  }
  return z;
}
}  // namespace

PositiveSelfStress positive_self_stress(const Eigen::MatrixXd& J, const Eigen::VectorXd& b) {
  const auto nc = J.rows(), n = J.cols();
  if (n == 0 || b.size() != n || nc < n)
    throw InvalidArgument("positive_self_stress: J must be Nc x n with Nc >= n >= 1 and b of size n, got " +
                          std::to_string(nc) + " x " + std::to_string(n) + " and " +
                          std::to_string(b.size()));
  PositiveSelfStress out;
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(J);
  if (qr.rank() < n) return out;
  out.full_rank = true;
  const auto k = nc - n;
  out.n_self_stresses = static_cast<int>(k) + 1;
  // J P = Q R, so J^T f = b is R1^T (Q1^T f) = P^T b: f = Q1 y + Q2 alpha, y = R1^-T P^T b.
  const Eigen::MatrixXd Q = qr.householderQ();
  const Eigen::VectorXd pb = qr.colsPermutation().transpose() * b;
  const Eigen::VectorXd y =
      qr.matrixR().topLeftCorner(n, n).triangularView<Eigen::Upper>().transpose().solve(pb);
  const Eigen::VectorXd f0 = Q.leftCols(n) * y;
  const Eigen::MatrixXd N = Q.rightCols(k);
  const double scale = f0.cwiseAbs().mean() > 0 ? f0.cwiseAbs().mean() : 1.0;
  auto finish = [&](const Eigen::VectorXd& f, double t) {
    out.f = f;
    out.t_star = t;
    out.balance_residual = (J.transpose() * f - b).cwiseAbs().maxCoeff();
    return out;
  };
  if (k == 0) return finish(f0, f0.minCoeff());

  // Phase 1, the LP: z = (alpha, t), slacks s = f0 + N alpha - t; minimise -t/mu - sum log s.
  Eigen::VectorXd z = Eigen::VectorXd::Zero(k + 1);
  z[k] = f0.minCoeff() - scale;  // every slack >= scale at the start
  auto slack = [&](const Eigen::VectorXd& v) -> Eigen::VectorXd {
    return f0 + N * v.head(k) - Eigen::VectorXd::Constant(nc, v[k]);
  };
  for (double mu = scale; mu >= kMuEnd * scale; mu *= 0.1) {
    auto value = [&](const Eigen::VectorXd& v) {
      const Eigen::VectorXd s = slack(v);
      if (!(s.minCoeff() > 0)) return static_cast<double>(INFINITY);
      return -v[k] / mu - s.array().log().sum();
    };
    auto grad_hess = [&](const Eigen::VectorXd& v, Eigen::VectorXd& g, Eigen::MatrixXd& H) {
      const Eigen::ArrayXd w = slack(v).array().inverse();
      g.resize(k + 1);
      g.head(k) = -N.transpose() * w.matrix();
      g[k] = -1.0 / mu + w.sum();
      H.resize(k + 1, k + 1);
      const Eigen::MatrixXd Nw = N.array().colwise() * w;  // rows of N scaled by 1/s_c
      H.topLeftCorner(k, k) = Nw.transpose() * Nw;
      H.topRightCorner(k, 1) = -Nw.transpose() * w.matrix();
      H.bottomLeftCorner(1, k) = H.topRightCorner(k, 1).transpose();
      H(k, k) = w.square().sum();
    };
    z = damped_newton(z, value, grad_hess, kDecrement);
  }
  const double t = z[k];
  Eigen::VectorXd alpha = z.head(k);
  if (!(t > 0)) return finish(f0 + N * alpha, t);

  // Phase 2, the analytic centre: minimise -sum log f over alpha, from the LP point (f > t > 0).
  // The set {f >= 0} is bounded for a contact network (sum shat_c f_c is the pressure), so the
  // centre exists; if Newton stalls the LP point is kept (still strictly positive).
  auto value_c = [&](const Eigen::VectorXd& a) {
    const Eigen::VectorXd f = f0 + N * a;
    return f.minCoeff() > 0 ? -f.array().log().sum() : static_cast<double>(INFINITY);
  };
  auto grad_hess_c = [&](const Eigen::VectorXd& a, Eigen::VectorXd& g, Eigen::MatrixXd& H) {
    const Eigen::ArrayXd w = (f0 + N * a).array().inverse();
    g = -N.transpose() * w.matrix();
    const Eigen::MatrixXd Nw = N.array().colwise() * w;
    H = Nw.transpose() * Nw;
  };
  const Eigen::VectorXd centre = damped_newton(alpha, value_c, grad_hess_c, kDecrement * 1e-10);
  const Eigen::VectorXd f = f0 + N * centre;
  return finish(f.minCoeff() > 0 ? f : Eigen::VectorXd(f0 + N * alpha), t);
}

}  // namespace jamfam
