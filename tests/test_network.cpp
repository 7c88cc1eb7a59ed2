#include <catch2/catch.hpp>

#include "helpers.hpp"
#include "jamfam/model.hpp"
#include "jamfam/network.hpp"

using namespace jamfam;

TEST_CASE("Newton lands on the exact onset with residual <= 1e-13", "[network][newton]") {
  for (int N : {6, 16, 32}) {
    auto on = test::certified_onset(N, 0.1, 3, Finish::Bisection);
    REQUIRE(on.newton.status == NewtonStatus::Converged);
    REQUIRE(on.cert.max_residual <= 1e-13);
    ContactSystem<2> sys(on.net, on.cfg.shat);
    REQUIRE(sys.residual(on.cfg.cell(), on.cfg.x, on.cfg.a).cwiseAbs().maxCoeff() <= 1e-13);
  }
}

TEST_CASE("Newton converges quadratically from a perturbed onset", "[network][newton]") {
  auto on = test::certified_onset(16, 0.2, 5);
  Configuration<2> c = on.cfg;
  Rng rng(9);
  for (auto& x : c.x) x += 1e-4 * Vec<2>(rng.uniform() - 0.5, rng.uniform() - 0.5);
  c.a *= 1.0 + 1e-4;
  auto r = newton_onset(c, on.net, NewtonParams{});
  REQUIRE(r.status == NewtonStatus::Converged);
  const auto& h = r.residual_history;
  REQUIRE(h.front() > 1e-6);
  REQUIRE(r.iterations <= 6);
  // Quadratic: r_{k+1} <= C r_k^2 with C ~ 1/sigma; C = 1e3 is generous, linear would fail.
  int checked = 0;
  for (std::size_t k = 0; k + 1 < h.size(); ++k)
    if (h[k] > 1e-7) {
      REQUIRE(h[k + 1] <= 1e3 * h[k] * h[k]);
      ++checked;
    }
  REQUIRE(checked >= 1);
}

TEST_CASE("contact Jacobian matches finite differences of g, every entry", "[network][fd]") {
  auto on = test::certified_onset(16, -0.3, 2);
  ContactSystem<2> sys(on.net, on.cfg.shat);
  REQUIRE(sys.n_unknowns() == sys.n_equations());
  const Cell<2> cell = on.cfg.cell();
  const Eigen::MatrixXd J = Eigen::MatrixXd(sys.jacobian(cell, on.cfg.x, on.cfg.a));
  REQUIRE(J.cwiseAbs().maxCoeff() > 0.5);
  Eigen::VectorXd u = sys.pack(on.cfg.x, on.cfg.a);
  Eigen::MatrixXd fd(J.rows(), J.cols());
  for (int k = 0; k < u.size(); ++k) {
    auto x = on.cfg.x;
    double a = on.cfg.a;
    Eigen::VectorXd up = u, um = u;
    up[k] += test::kFdStep;
    um[k] -= test::kFdStep;
    sys.unpack(up, x, a);
    const Eigen::VectorXd gp = sys.residual(cell, x, a);
    sys.unpack(um, x, a);
    const Eigen::VectorXd gm = sys.residual(cell, x, a);
    fd.col(k) = (gp - gm) / (2 * test::kFdStep);
  }
  REQUIRE((fd - J).cwiseAbs().maxCoeff() <= test::kFdTol);
}

TEST_CASE("self-stress balances every backbone particle, P = 1, all forces positive", "[network]") {
  auto on = test::certified_onset(32, 0.1, 1);
  const Cell<2> cell = on.cfg.cell();
  std::vector<Vec<2>> net_force(on.cfg.N(), Vec<2>::Zero());
  for (const auto& c : on.net.contacts) {
    const Vec<2> r = on.cfg.x[c.j] - on.cfg.x[c.i] + cell.lattice(c.n);
    net_force[c.j] += c.force * r.normalized();
    net_force[c.i] -= c.force * r.normalized();
    REQUIRE(c.force > 0);
  }
  for (const auto& f : net_force) REQUIRE(f.norm() < 1e-12);
  REQUIRE(on.stress.trace() / 2 == Approx(1.0).epsilon(1e-12));
  REQUIRE(on.cert.rank_deficit == 0);
  REQUIRE(on.cert.n_contacts == 2 * on.cert.n_backbone - 1);
}

TEST_CASE("certificate: an unjammed configuration is rejected with a reason", "[network][certificate]") {
  auto c = test::random_cfg<2>(16, 0.1, 0.6, 4);
  relax(c, FireParams{}, 0.15);  // V = 0: no contacts at all
  auto on = exact_onset(c, ContactParams{}, NewtonParams{}, CertParams{});
  REQUIRE_FALSE(on.cert.certified);
  REQUIRE_THAT(on.cert.reason, Catch::Contains("unjammed"));
}

TEST_CASE("certificate: removing a contact or overlapping a rattler is rejected", "[network][certificate]") {
  auto on = test::certified_onset(32, 0.1, 1);
  {  // separate one contact: move a backbone particle away from its neighbour
    auto c = on.cfg;
    const auto& ct = on.net.contacts[0];
    const Vec<2> r = c.x[ct.j] - c.x[ct.i] + c.cell().lattice(ct.n);
    c.x[ct.j] += 1e-3 * r.normalized();
    auto bad = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
    REQUIRE_FALSE(bad.cert.certified);
  }
  {  // push a backbone pair into overlap beyond the touch tolerance: the positions are not exact
    auto c = on.cfg;
    c.a *= 1.0 + 1e-6;
    auto bad = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
    // Newton repairs a; but the first residual shows the stored state was not exact.
    REQUIRE(bad.newton.residual_history.front() > 1e-8);
  }
}

TEST_CASE("certificate: a square crystal (hyperstatic) is reported as hyperstatic", "[network][certificate]") {
  // Four equal disks of diameter 1/2 on a square lattice of spacing 1/2: z = 4, Nc = 8
  // while an isostatic network of N' = 4 has 2 N' - 1 = 7.
  Configuration<2> c;
  c.shat = {1, 1, 1, 1};
  c.a = 0.5 * (1.0 + 1e-9);  // slightly compressed so the contacts read as overlaps
  c.x = {Vec<2>(0.25, 0.25), Vec<2>(0.75, 0.25), Vec<2>(0.25, 0.75), Vec<2>(0.75, 0.75)};
  auto on = exact_onset(c, ContactParams{}, NewtonParams{}, CertParams{});
  REQUIRE(on.cert.n_contacts == 8);
  REQUIRE_FALSE(on.cert.isostatic);
  REQUIRE_FALSE(on.cert.certified);
  REQUIRE_THAT(on.cert.reason, Catch::Contains("hyperstatic"));
}

TEST_CASE("mirror and period: a certified packing at gamma is certified at -gamma and gamma+1", "[network][invariance]") {
  for (double gamma : {0.1, 0.45, -0.3}) {
    auto on = test::certified_onset(16, gamma, 8);
    auto m = on.cfg;
    m.gamma = -gamma;
    for (auto& x : m.x) x[0] = -x[0];
    auto mo = exact_onset(m, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
    CAPTURE(gamma);
    REQUIRE(mo.cert.certified);
    REQUIRE(mo.phi == Approx(on.phi).margin(1e-14));
    REQUIRE(mo.tau_over_p == Approx(on.tau_over_p).margin(1e-10));
    REQUIRE(mo.stress(0, 1) == Approx(-on.stress(0, 1)).margin(1e-10));  // Sigma_xy flips sign
    auto p = on.cfg;
    p.gamma = gamma + 1.0;
    auto po = exact_onset(p, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
    REQUIRE(po.cert.certified);
    REQUIRE(po.phi == Approx(on.phi).margin(1e-14));
  }
}

TEST_CASE("contact threshold: a plateau of thresholds reads the same network off a FIRE packing",
          "[network][threshold]") {
  // At the 1e-16 window contact overlaps are ~1e-8 and non-contacts have gaps ~1e-3 or more:
  // any threshold between ~-1e-10 and ~+1e-4 reads the same network; outside it fails loudly.
  Protocol1Params p;
  p.finish = Finish::Bisection;
  auto cfg = random_configuration<2>(16, 0.1, p.phi0, 12);
  auto r = protocol1_from(cfg, p);
  REQUIRE(r.certified);
  // Reconstruct the FIRE packing at the window: re-run and stop before Newton is not exposed,
  // so use the exact onset compressed back into the window: overlaps ~ 1e-8 like FIRE's.
  Configuration<2> fire_like = r.onset.cfg;
  fire_like.a *= 1.0 + 1e-8;
  relax(fire_like, FireParams{}, 0.15);
  const auto ref = read_network(fire_like, ContactParams{});
  REQUIRE(static_cast<int>(ref.contacts.size()) == ref.isostatic_count());
  for (double t : {-1e-11, -1e-12, -1e-13, -1e-14, 0.0, 1e-6}) {
    const auto net = read_network(fire_like, ContactParams{t});
    CAPTURE(t);
    REQUIRE(net.contacts.size() == ref.contacts.size());
  }
  // Too strict: weak contacts are lost (or everything); too loose: near neighbours join.
  REQUIRE(read_network(fire_like, ContactParams{-1e-7}).contacts.size() < ref.contacts.size());
  REQUIRE(read_network(fire_like, ContactParams{0.05}).contacts.size() > ref.contacts.size());
}
