#include <catch2/catch.hpp>
#include <set>

#include "helpers.hpp"
#include "jamfam/model.hpp"
#include "jamfam/network.hpp"

using namespace jamfam;

TEST_CASE("Newton from the FIRE packing lands on the exact onset with residual <= 1e-13",
          "[network][newton]") {
  for (int N : {6, 16, 32}) {
    Protocol1Params p;
    p.finish = Finish::Bisection;
    auto r = protocol1<2>(N, 0.1, 3, p);
    REQUIRE(r.certified);
    // Solve again from the FIRE packing itself (overlaps ~1e-8), not from the exact onset.
    const auto net = read_network(r.fire_packing, ContactParams{});
    auto nr = newton_onset(r.fire_packing, net, NewtonParams{});
    REQUIRE(nr.status == NewtonStatus::Converged);
    REQUIRE(nr.residual_history.front() > 1e-10);  // the start is not exact ...
    REQUIRE(nr.iterations >= 1);
    ContactSystem<2> sys(net, r.fire_packing.shat);
    REQUIRE(sys.residual(r.fire_packing.cell(), nr.x, nr.a).cwiseAbs().maxCoeff() <=
            1e-13);  // ... the end is
    REQUIRE(packing_fraction(2, r.fire_packing.shat, nr.a, 1.0) == Approx(r.onset.phi).margin(1e-14));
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

TEST_CASE("certificate: a separated contact or an overlapping rattler is rejected",
          "[network][certificate]") {
  // A packing with a rattler (seed found by scanning; the fixture fails loudly if not).
  Onset<2> on;
  bool found = false;
  for (std::uint64_t s = 0; s < 40 && !found; ++s) {
    on = test::certified_onset(32, 0.1, s);
    found = on.cert.n_rattlers > 0;
  }
  REQUIRE(found);
  {  // separate one contact: move a backbone particle away from its neighbour
    auto c = on.cfg;
    const auto& ct = on.net.contacts[0];
    const Vec<2> r = c.x[ct.j] - c.x[ct.i] + c.cell().lattice(ct.n);
    c.x[ct.j] += 1e-3 * r.normalized();
    auto bad = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
    REQUIRE_FALSE(bad.cert.certified);
  }
  {  // push a rattler into a backbone particle: 1e-6 overlap
    auto c = on.cfg;
    int rat = -1;
    for (int k = 0; k < c.N(); ++k)
      if (on.net.rattler[k]) rat = k;
    int nb = -1;
    double best = 1e9;
    Vec<2> best_r;
    auto pairs = all_image_pairs<2>(c.cell(), c.x, [&](int, int) { return 0.6; });
    for (const auto& p : pairs) {
      if ((p.i != rat && p.j != rat) || p.i == p.j) continue;
      const int other = p.i == rat ? p.j : p.i;
      if (on.net.rattler[other]) continue;
      const double gap = p.r.norm() - c.a * 0.5 * (c.shat[p.i] + c.shat[p.j]);
      if (gap < best) best = gap, nb = other, best_r = p.i == rat ? Vec<2>(-p.r) : Vec<2>(p.r);
    }
    REQUIRE(nb >= 0);
    // best_r points from the neighbour to the rattler; move the rattler along -best_r.
    c.x[rat] -= (best + 1e-6) * best_r.normalized();
    auto bad = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
    REQUIRE_FALSE(bad.cert.certified);
    REQUIRE_THAT(bad.cert.reason, Catch::Contains("overlapping"));
  }
}

TEST_CASE("certificate: a square crystal (hyperstatic) is reported as hyperstatic",
          "[network][certificate]") {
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

TEST_CASE("mirror and period: a certified packing at gamma is certified at -gamma and gamma+1",
          "[network][invariance]") {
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
  // At the 1e-16 window contact overlaps are ~1e-8 and non-contacts have gaps >~ 1e-4:
  // thresholds between -1e-11 and +1e-6 read the same contact set; outside it fails loudly.
  Protocol1Params p;
  p.finish = Finish::Bisection;
  for (std::uint64_t seed : {12u, 13u, 14u}) {
    auto r = protocol1<2>(16, 0.1, seed, p);
    REQUIRE(r.certified);
    const auto& fire = r.fire_packing;  // the real FIRE packing handed to Newton
    auto contact_set = [&](double t) {
      std::set<std::tuple<int, int, std::array<int, 2>>> out;
      for (const auto& c : read_network(fire, ContactParams{t}).contacts) out.insert({c.i, c.j, c.n});
      return out;
    };
    const auto ref = contact_set(ContactParams{}.gap_threshold);
    REQUIRE(static_cast<int>(ref.size()) == read_network(fire, ContactParams{}).isostatic_count());
    for (double t : {-1e-11, -1e-12, -1e-14, 0.0, 1e-6}) {
      CAPTURE(seed, t);
      REQUIRE(contact_set(t) == ref);
    }
    REQUIRE(contact_set(-1e-7).size() < ref.size());  // too strict: real contacts lost
    REQUIRE(contact_set(0.05).size() > ref.size());   // too loose: neighbours join
  }
}
