// positive_self_stress (network/self_stress.hpp) against its twins: a brute-force LP by vertex
// enumeration in the forces themselves (no null-space basis), the optimality condition of the
// analytic centre, and cases with a known answer.
#include <catch2/catch.hpp>
#include <random>
#include <vector>

#include "jamfam/network/network.hpp"
#include "jamfam/network/self_stress.hpp"

using namespace jamfam;

namespace {
// A contact-Jacobian-like Nc x n matrix: random direction-cosine columns and a last column
// -shat (shat in [0.5, 0.7]: the diameter-scale column, which makes {f >= 0} bounded).
Eigen::MatrixXd random_jacobian(int nc, int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), s(0.5, 0.7);
  Eigen::MatrixXd J(nc, n);
  for (int c = 0; c < nc; ++c) {
    for (int j = 0; j + 1 < n; ++j) J(c, j) = u(rng);
    J(c, n - 1) = -s(rng);
  }
  return J;
}

// max t s.t. J^T f = b, f >= t, by enumerating vertices: k + 1 = Nc - n + 1 forces equal to t
// and the n balance equations make a square system in (f, t). -inf if no vertex is feasible.
double brute_force_t_star(const Eigen::MatrixXd& J, const Eigen::VectorXd& b) {
  const int nc = static_cast<int>(J.rows()), n = static_cast<int>(J.cols()), m = nc - n + 1;
  double best = -INFINITY;
  std::vector<int> pick(m);
  for (int i = 0; i < m; ++i) pick[i] = i;
  for (;;) {
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(nc + 1, nc + 1);
    Eigen::VectorXd r = Eigen::VectorXd::Zero(nc + 1);
    A.topLeftCorner(n, nc) = J.transpose();
    r.head(n) = b;
    for (int i = 0; i < m; ++i) A(n + i, pick[i]) = 1.0, A(n + i, nc) = -1.0;
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(A);
    if (lu.isInvertible()) {
      const Eigen::VectorXd z = lu.solve(r);
      const double t = z[nc];
      if ((z.head(nc).array() >= t - 1e-11).all()) best = std::max(best, t);
    }
    int i = m - 1;  // next combination
    while (i >= 0 && pick[i] == nc - m + i) --i;
    if (i < 0) break;
    ++pick[i];
    for (int j = i + 1; j < m; ++j) pick[j] = pick[j - 1] + 1;
  }
  return best;
}
}  // namespace

TEST_CASE("positive self-stress: t* equals the brute-force LP over the forces, for k = 1, 2, 3",
          "[network][self-stress]") {
  std::mt19937 rng(11);
  int positive = 0, negative = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const int n = 4 + trial % 4, k = 1 + trial % 3, nc = n + k;
    const Eigen::MatrixXd J = random_jacobian(nc, n, rng);
    // b from a force vector that is positive in half the trials, of mixed sign in the others.
    std::uniform_real_distribution<double> fp(0.2, 1.0), fm(-1.0, 1.0);
    Eigen::VectorXd ft(nc);
    for (int c = 0; c < nc; ++c) ft[c] = trial % 2 ? fp(rng) : fm(rng);
    const Eigen::VectorXd b = J.transpose() * ft;
    const auto r = positive_self_stress(J, b);
    CAPTURE(trial, n, k);
    REQUIRE(r.full_rank);
    REQUIRE(r.n_self_stresses == k + 1);
    const double bf = brute_force_t_star(J, b);
    // The barrier's gap is <= Nc mu_end = Nc 1e-14 f_mean; 1e-10 covers it and the brute
    // force's round-off (condition numbers of the random vertex systems ~1e3).
    REQUIRE(r.t_star == Approx(bf).margin(1e-10));
    REQUIRE(r.t_star <= bf + 1e-12);  // a barrier iterate is feasible: never above the optimum
    REQUIRE(r.balance_residual < 1e-12);
    (r.t_star > 0 ? positive : negative)++;
    if (r.t_star > 0) {
      // The analytic centre: strictly positive, and 1/f lies in range(J) (the gradient of
      // sum log f vanishes on the null space of J^T), checked without the solver's basis.
      REQUIRE(r.f.minCoeff() > 0);
      const Eigen::VectorXd w = r.f.cwiseInverse();
      const Eigen::VectorXd x = J.colPivHouseholderQr().solve(w);
      REQUIRE((J * x - w).norm() <= 1e-9 * w.norm());
    }
  }
  REQUIRE(positive >= 20);  // both kinds of answer were exercised
  REQUIRE(negative >= 5);
}

TEST_CASE("positive self-stress: known answers (uniform forces, isostatic, rank-deficient)",
          "[network][self-stress]") {
  // One unknown (the diameter scale): sum_c f_c = 6 with Nc = 12 contacts. Every self-stress
  // with equal forces is the optimum, t* = 0.5, and the centre is uniform.
  const Eigen::MatrixXd J1 = -Eigen::MatrixXd::Ones(12, 1);
  const auto r1 = positive_self_stress(J1, Eigen::VectorXd::Constant(1, -6.0));
  REQUIRE(r1.n_self_stresses == 12);
  REQUIRE(r1.t_star == Approx(0.5).margin(1e-12));
  REQUIRE((r1.f.array() - 0.5).abs().maxCoeff() < 1e-12);
  // Isostatic (square): f = J^-T b, one self-stress.
  std::mt19937 rng(3);
  const Eigen::MatrixXd J2 = random_jacobian(5, 5, rng);
  const Eigen::VectorXd b2 = J2.transpose() * Eigen::VectorXd::LinSpaced(5, 0.1, 0.5);
  const auto r2 = positive_self_stress(J2, b2);
  REQUIRE(r2.n_self_stresses == 1);
  REQUIRE(r2.t_star == Approx(0.1).margin(1e-12));
  REQUIRE((r2.f - Eigen::VectorXd::LinSpaced(5, 0.1, 0.5)).cwiseAbs().maxCoeff() < 1e-12);
  // A repeated column: rank deficient, no P = 1 self-stress is determined.
  Eigen::MatrixXd J3 = random_jacobian(8, 4, rng);
  J3.col(1) = J3.col(0);
  REQUIRE_FALSE(positive_self_stress(J3, Eigen::VectorXd::Ones(4)).full_rank);
  REQUIRE_THROWS(positive_self_stress(J3.topRows(3), Eigen::VectorXd::Ones(4)));
}

TEST_CASE("positive self-stress of a crystal: the 4 x 4 triangular crystal in the pure-shear cell",
          "[network][self-stress]") {
  // N = 16 equal disks touching their 6 neighbours: it fits the pure-shear cell with
  // (1 + e)^2 = Lx / Ly = 4 d / (4 sqrt(3)/2 d) = 2 / sqrt(3) (a triangular crystal fits no
  // Lees-Edwards cell: L^2 would be an integer times sqrt(3)/2 d^2). Nc = 3 N = 48 contacts,
  // D N - D + 1 = 31 unknowns: 17 beyond the isostatic count, 18 self-stresses; the rigidity
  // rank is full (2 N - 2 = 30). By symmetry every contact carries the same force at the
  // optimum and at the analytic centre: sum_c f_c = D V / a at P = 1, f = 2 / (48 d).
  Configuration<2> c;
  c.L = 1.0, c.gamma = 0.0, c.pure = std::sqrt(2.0 / std::sqrt(3.0)) - 1.0;
  const double d = (1.0 + c.pure) / 4.0;
  c.a = d;
  c.shat.assign(16, 1.0);
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i)
      c.x.push_back({(i + 0.5 * (j % 2) + 0.25) * d, (j + 0.5) * std::sqrt(3.0) / 2 * d});
  ContactParams cp;
  cp.gap_threshold = 1e-9;  // the crystal touches to round-off
  const auto net = read_network(c, cp);
  REQUIRE(net.contacts.size() == 48u);
  REQUIRE(net.n_backbone() == 16);
  const ContactSystem<2> sys(net, c.shat);
  const Eigen::MatrixXd J(sys.jacobian(c.cell(), c.x, c.a));
  const auto r = positive_self_stress(J, sys.self_stress_rhs(c.cell(), c.a));
  REQUIRE(r.full_rank);
  REQUIRE(r.n_self_stresses == 18);
  REQUIRE(r.t_star == Approx(2.0 / (48 * d)).epsilon(1e-12));
  REQUIRE((r.f.array() - 2.0 / (48 * d)).abs().maxCoeff() < 1e-12);
  REQUIRE(r.balance_residual < 1e-12);
}
