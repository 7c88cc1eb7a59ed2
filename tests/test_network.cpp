#include <catch2/catch.hpp>
#include <cmath>
#include <set>

#include "continuation.hpp"
#include "helpers.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/network/network.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/solvers/settle.hpp"

using namespace jamfam;

// Dimension-generic tests run for D = 2 (disks) and D = 3 (spheres). System sizes: 3D
// packings below N ~ 12 are often hyperstatic (small-cell crystallites), so 3D uses 12+.
TEMPLATE_TEST_CASE_SIG(
    "Newton from a relabelled, lattice-shifted, translated FIRE packing lands on the same exact onset",
    "[network][newton]", ((int D), D), 2, 3) {
  for (int N : D == 2 ? std::vector<int>{6, 16, 32} : std::vector<int>{12, 16, 32}) {
    Protocol1Params p;
    p.finish = Finish::Bisection;
    auto r = protocol1<D>(N, 0.1, 3, p);
    CAPTURE(N);
    REQUIRE(r.certified);
    // Another input than protocol 1's own: the FIRE packing (overlaps ~1e-8) with the labels
    // reversed, every particle moved by a random lattice vector, and all moved by one vector.
    Configuration<D> c = r.fire_packing;
    const Cell<D> cell = c.cell();
    Rng rng(17);
    Vec<D> t;
    for (int k = 0; k < D; ++k) t[k] = rng.uniform();
    for (int k = 0; k < N; ++k) {
      IVec<D> m;
      for (int q = 0; q < D; ++q) m[q] = static_cast<int>(std::floor(5 * rng.uniform())) - 2;
      c.x[k] = r.fire_packing.x[N - 1 - k] + cell.lattice(m) + t;
      c.shat[k] = r.fire_packing.shat[N - 1 - k];
    }
    const auto net = read_network(c, ContactParams{});
    auto nr = newton_onset(c, net, NewtonParams{});
    REQUIRE(nr.status == NewtonStatus::Converged);
    REQUIRE(nr.residual_history.front() > 1e-10);  // the start is not exact ...
    ContactSystem<D> sys(net, c.shat);
    REQUIRE(sys.residual(cell, nr.x, nr.a).cwiseAbs().maxCoeff() <= 1e-13);  // ... the end is
    // The same packing: phi to round-off, the same network up to the relabelling.
    REQUIRE(std::abs(packing_fraction(D, c.shat, nr.a, 1.0) - r.onset.phi) <= 1e-14);
    REQUIRE(network_key(net, c.shat, 0.1) == network_key(r.onset.net, r.onset.cfg.shat, 0.1));
  }
}

TEMPLATE_TEST_CASE_SIG("Newton converges quadratically from a perturbed onset (order >= 1.7)",
                       "[network][newton]", ((int D), D), 2, 3) {
  auto on = test::certified_onset<D>(16, 0.2, 5);
  Configuration<D> c = on.cfg;
  Rng rng(9);
  for (auto& x : c.x)
    for (int k = 0; k < D; ++k) x[k] += 1e-3 * (rng.uniform() - 0.5);
  c.a *= 1.0 + 1e-3;
  auto r = newton_onset(c, on.net, NewtonParams{});
  REQUIRE(r.status == NewtonStatus::Converged);
  const auto& h = r.residual_history;
  REQUIRE(h.front() > 1e-5);
  // Order of convergence from three consecutive residuals above the round-off floor (1e-12):
  // p = log(r2 / r1) / log(r1 / r0) is 2 for Newton and 1 for a chord or any linear method.
  int checked = 0;
  for (std::size_t k = 0; k + 2 < h.size(); ++k)
    if (h[k + 2] > 1e-12) {
      const double order = std::log(h[k + 2] / h[k + 1]) / std::log(h[k + 1] / h[k]);
      CAPTURE(k, h[k], h[k + 1], h[k + 2], order);
      REQUIRE(order >= 1.7);
      ++checked;
    }
  REQUIRE(checked >= 1);
}

TEMPLATE_TEST_CASE_SIG("contact Jacobian matches finite differences of g, every entry", "[network][fd]",
                       ((int D), D), 2, 3) {
  auto on = test::certified_onset<D>(16, -0.3, 2);
  ContactSystem<D> sys(on.net, on.cfg.shat);
  REQUIRE(sys.n_unknowns() == sys.n_equations());
  const Cell<D> cell = on.cfg.cell();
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

TEMPLATE_TEST_CASE_SIG("self-stress balances every backbone particle, P = 1, all forces positive",
                       "[network]", ((int D), D), 2, 3) {
  auto on = test::certified_onset<D>(32, 0.1, 1);
  const Cell<D> cell = on.cfg.cell();
  std::vector<Vec<D>> net_force(on.cfg.N(), Vec<D>::Zero());
  for (const auto& c : on.net.contacts) {
    const Vec<D> r = on.cfg.x[c.j] - on.cfg.x[c.i] + cell.lattice(c.n);
    net_force[c.j] += c.force * r.normalized();
    net_force[c.i] -= c.force * r.normalized();
    REQUIRE(c.force > 0);
  }
  for (const auto& f : net_force) REQUIRE(f.norm() < 1e-12);
  REQUIRE(on.stress.trace() / D == Approx(1.0).epsilon(1e-12));
  REQUIRE(on.cert.rank_deficit == 0);
  REQUIRE(on.cert.n_contacts == D * on.cert.n_backbone - D + 1);
}

TEMPLATE_TEST_CASE_SIG("certificate: an unjammed configuration is rejected with a reason",
                       "[network][certificate]", ((int D), D), 2, 3) {
  auto c = test::random_cfg<D>(16, 0.1, D == 2 ? 0.6 : 0.45, 4);
  relax(c, FireParams{}, 0.15);  // V = 0: no contacts at all
  auto on = exact_onset(c, ContactParams{}, NewtonParams{}, CertParams{});
  REQUIRE_FALSE(on.cert.certified);
  REQUIRE_THAT(on.cert.reason, Catch::Contains("unjammed"));
}

TEMPLATE_TEST_CASE_SIG("certificate: a separated contact or an overlapping rattler is rejected",
                       "[network][certificate]", ((int D), D), 2, 3) {
  // A packing with a rattler (seed found by scanning; the fixture fails loudly if not).
  Onset<D> on;
  bool found = false;
  for (std::uint64_t s = 0; s < 40 && !found; ++s) {
    on = test::certified_onset<D>(32, 0.1, s);
    found = on.cert.n_rattlers > 0;
  }
  REQUIRE(found);
  {  // separate one contact: move a backbone particle away from its neighbour
    auto c = on.cfg;
    const auto& ct = on.net.contacts[0];
    const Vec<D> r = c.x[ct.j] - c.x[ct.i] + c.cell().lattice(ct.n);
    c.x[ct.j] += 1e-3 * r.normalized();
    auto bad = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
    REQUIRE_FALSE(bad.cert.certified);
    // The opened contact is no longer read (and the moved particle's other contacts open
    // too): fewer contacts than the isostatic count.
    REQUIRE_THAT(bad.cert.reason, Catch::Contains("hypostatic"));
  }
  {  // push a rattler into a backbone particle: 1e-6 overlap
    auto c = on.cfg;
    int rat = -1;
    for (int k = 0; k < c.N(); ++k)
      if (on.net.rattler[k]) rat = k;
    int nb = -1;
    double best = 1e9;
    Vec<D> best_r = Vec<D>::Zero();
    auto pairs = all_image_pairs<D>(c.cell(), c.x, [&](int, int) { return 0.6; });
    for (const auto& p : pairs) {
      if ((p.i != rat && p.j != rat) || p.i == p.j) continue;
      const int other = p.i == rat ? p.j : p.i;
      if (on.net.rattler[other]) continue;
      const double gap = p.r.norm() - c.a * 0.5 * (c.shat[p.i] + c.shat[p.j]);
      if (gap < best) best = gap, nb = other, best_r = p.i == rat ? Vec<D>(-p.r) : Vec<D>(p.r);
    }
    REQUIRE(nb >= 0);
    // best_r points from the neighbour to the rattler; move the rattler along -best_r.
    c.x[rat] -= (best + 1e-6) * best_r.normalized();
    auto bad = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
    REQUIRE_FALSE(bad.cert.certified);
    REQUIRE_THAT(bad.cert.reason, Catch::Contains("overlapping"));
  }
}

TEMPLATE_TEST_CASE_SIG(
    "certificate: a square / simple cubic crystal (hyperstatic) is reported as hyperstatic",
    "[network][certificate]", ((int D), D), 2, 3) {
  // 2^D equal particles of diameter 1/2 on a (hyper)cubic lattice of spacing 1/2: z = 2D, so
  // Nc = D 2^D (8 disks, 24 spheres) while an isostatic network of N' = 2^D has D N' - D + 1.
  Configuration<D> c;
  const int n = 1 << D;
  c.shat.assign(n, 1.0);
  c.a = 0.5 * (1.0 + 1e-9);  // slightly compressed so the contacts read as overlaps
  for (int k = 0; k < n; ++k) {
    Vec<D> x;
    for (int d = 0; d < D; ++d) x[d] = 0.25 + 0.5 * ((k >> d) & 1);
    c.x.push_back(x);
  }
  auto on = exact_onset(c, ContactParams{}, NewtonParams{}, CertParams{});
  REQUIRE(on.cert.n_contacts == D * n);
  REQUIRE(on.cert.n_backbone == n);
  REQUIRE_FALSE(on.cert.isostatic);
  REQUIRE_FALSE(on.cert.certified);
  // The rigidity matrix splits by axis: along each axis the 2^(D-1) lines of two particles
  // carry two contacts each with equal rows, rank 1 per line. Rank D 2^(D-1) of D 2^D - D
  // (4 of 6 disks, 12 of 21 spheres): the rows can slide; Nc - rank = D 2^(D-1)
  // self-stresses (4, 12).
  const int rank = D * (n / 2), full = D * n - D;
  REQUIRE(on.cert.rank_deficit == full - rank);
  REQUIRE_THAT(on.cert.reason,
               Catch::Contains("rank loss: hyperstatic network (Nc = " + std::to_string(D * n) +
                               " > D N' - D + 1 = " + std::to_string(D * n - D + 1) +
                               ") is not rigid (rigidity rank " + std::to_string(rank) + " of " +
                               std::to_string(full) + ")"));
}

TEST_CASE("rattler rule: a particle with exactly D contacts is a rattler, with D + 1 it is not",
          "[network][rattler]") {
  // The square crystal of 4 disks (diameter 1/2, slightly compressed: every particle has 4
  // contacts) with a small fifth disk in one hole, touching exactly 2 = D crystal disks.
  Configuration<2> c;
  const double r_small = 0.05;  // radius, in units of L (shat = 2 r / a)
  c.a = 0.5 * (1.0 + 1e-9);
  c.shat = {1.0, 1.0, 1.0, 1.0, 2 * r_small / c.a};
  for (int k = 0; k < 4; ++k) c.x.push_back(Vec<2>(0.25 + 0.5 * (k & 1), 0.25 + 0.5 * (k >> 1)));
  // Above the midpoint of disks 0 (0.25, 0.25) and 1 (0.75, 0.25), at distance
  // (sigma_0 + sigma_small) / 2 (1 - 1e-9) from both; it is 0.418 > 0.3 from disks 2 and 3.
  const double touch = 0.5 * c.a * (1.0 + c.shat[4]) * (1.0 - 1e-9);
  c.x.push_back(Vec<2>(0.5, 0.25 + std::sqrt(touch * touch - 0.0625)));
  const auto net = read_network(c, ContactParams{});
  int z = 0;
  for (const auto& p : all_image_pairs<2>(
           c.cell(), c.x, [&](int i, int j) { return c.a * 0.5 * (c.shat[i] + c.shat[j]) * (1 - 1e-12); }))
    z += (p.i == 4) + (p.j == 4);
  REQUIRE(z == 2);  // the fixture: exactly D contacts
  REQUIRE(net.rattler[4] == 1);
  REQUIRE(net.n_backbone() == 4);
  for (const auto& ct : net.contacts) REQUIRE((ct.i != 4 && ct.j != 4));
  REQUIRE(net.contacts.size() == 8u);
  // Moved into the hole's centre it touches all four (D + 1 = 3 or more): backbone.
  c.shat[4] = 2 * (std::sqrt(0.125) - 0.25) / c.a * (1 + 1e-8);  // radius 0.1036, slightly overlapping
  c.x[4] = Vec<2>(0.5, 0.5);
  REQUIRE(read_network(c, ContactParams{}).rattler[4] == 0);
}

TEMPLATE_TEST_CASE_SIG("certificate: an isostatic network with a negative force is rejected",
                       "[network][certificate]", ((int D), D), 2, 3) {
  // Past a force-zero end the family's network still solves g = 0 (an attractive contact):
  // the network is isostatic and rigid, Newton converges, only the force sign is wrong.
  int checked = 0;
  for (std::uint64_t seed = 0; seed < 30 && checked < 2; ++seed) {
    const auto r = protocol1<D>(D == 2 ? 6 : 12, 0.3, seed, Protocol1Params{});
    if (!r.certified) continue;
    for (int dir : {-1, +1}) {
      const auto b = trace_branch(r.onset.cfg, r.onset.net, dir, ContinuationParams{});
      if (b.end != EndType::ForceZero) continue;
      Configuration<D> c = b.end_cfg;
      c.gamma = b.end_gamma + dir * 1e-6;
      const auto nr = newton_onset(c, r.onset.net, NewtonParams{});
      REQUIRE(nr.status == NewtonStatus::Converged);
      c.x = nr.x, c.a = nr.a;
      const auto on = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
      CAPTURE(seed, dir, on.cert.reason, on.cert.min_force);
      if (on.net.contacts.size() != r.onset.net.contacts.size()) continue;  // a rattler's cage closed
      REQUIRE(on.cert.isostatic);
      REQUIRE(on.cert.rank_deficit == 0);
      REQUIRE(on.cert.min_force < -1e-9);  // ~ slope x 1e-6 past the zero
      REQUIRE_FALSE(on.cert.certified);
      REQUIRE_THAT(on.cert.reason, Catch::Contains("non-positive contact force"));
      ++checked;
      break;
    }
  }
  REQUIRE(checked >= 2);
}

TEMPLATE_TEST_CASE_SIG("mirror and period: a certified packing at gamma is certified at -gamma and gamma+1",
                       "[network][invariance]", ((int D), D), 2, 3) {
  for (double gamma : {0.1, 0.45, -0.3}) {
    auto on = test::certified_onset<D>(16, gamma, 8);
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

TEMPLATE_TEST_CASE_SIG("contact threshold: a plateau of thresholds reads the same network off a FIRE packing",
                       "[network][threshold]", ((int D), D), 2, 3) {
  // At the 1e-16 window contact overlaps are ~1e-8 and non-contacts have gaps >~ 1e-4:
  // thresholds between -1e-11 and +1e-6 read the same contact set; outside it fails loudly.
  Protocol1Params p;
  p.finish = Finish::Bisection;
  for (std::uint64_t seed : {12u, 13u, 14u}) {
    auto r = protocol1<D>(16, 0.1, seed, p);
    REQUIRE(r.certified);
    const auto& fire = r.fire_packing;  // the real FIRE packing handed to Newton
    auto contact_set = [&](double t) {
      std::set<std::tuple<int, int, IVec<D>>> out;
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

TEMPLATE_TEST_CASE_SIG("settle_rattlers moving the rattlers alone = FIRE over all N with the backbone held",
                       "[network][rattlers]", ((int D), D), 2, 3) {
  // The brute force: the whole system in FIRE, every backbone force zeroed (as settle_rattlers
  // did before it moved the rattlers alone). The FIRE steps must be the same ones, so the
  // rattlers land on the same bits.
  const int N = D == 2 ? 16 : 12;
  int compared = 0, fits = 0, misfits = 0;
  for (int seed = 0; seed < 80 && compared < 4; ++seed) {
    auto r = protocol1<D>(N, 0.1, seed, Protocol1Params{});
    if (!r.certified || r.onset.net.n_backbone() == N) continue;
    Configuration<D> c = r.onset.cfg;
    // Push each rattler 0.2 small diameters towards its nearest particle: FIRE has work to do.
    const double ds = small_diameter(c);
    const Cell<D> cell = c.cell();
    for (int k = 0; k < N; ++k) {
      if (!r.onset.net.rattler[k]) continue;
      Vec<D> best = Vec<D>::Zero();
      double bn = INFINITY;
      for (const auto& q : all_image_pairs<D>(cell, c.x, [&](int, int) { return 0.6; }))
        if ((q.i == k) != (q.j == k) && q.r.norm() < bn)
          bn = q.r.norm(), best = q.i == k ? q.r : Vec<D>(-q.r);
      c.x[k] += 0.2 * ds * best.normalized();
    }
    // A margin they fit with, and one too wide for most cages (FIRE then ends at an
    // overlapping minimum, by the per-particle force test).
    for (double margin : {1e-9, 0.3}) {
      Configuration<D> fast = c, ref = c;
      const FireParams fp;
      const bool ok_fast = settle_rattlers(fast, r.onset.net, fp, 0.15, margin);
      const double a_settle = ref.a * (1.0 + margin);
      PairList<D> pl;
      const auto& net = r.onset.net;
      auto rebuild = [&](const std::vector<Vec<D>>& x) {
        pl.build(cell, x, ref.shat, a_settle, 0.15 * ds);
        std::erase_if(pl.pairs,
                      [&](const ListedPair<D>& q) { return !net.rattler[q.i] && !net.rattler[q.j]; });
      };
      rebuild(ref.x);
      EnergyFn<D> fn = [&](const std::vector<Vec<D>>& x, std::vector<Vec<D>>* g) {
        if (pl.stale(x, a_settle)) rebuild(x);
        const double v = energy_gradient(pl, x, a_settle, g);
        for (int k = 0; k < N; ++k)
          if (!net.rattler[k]) (*g)[k].setZero();
        return v;
      };
      FireParams q = fp;
      q.energy_floor = 0.0;
      const auto res = fire_minimise<D>(ref.x, fn, q, ds);
      const bool ok_ref = !is_failure(res.status) && res.energy == 0.0;
      REQUIRE(ok_fast == ok_ref);
      fits += ok_ref, misfits += !ok_ref;
      REQUIRE(res.iterations > 3);  // the push made FIRE work
      if (!is_failure(res.status))
        for (int k = 0; k < N; ++k) REQUIRE((fast.x[k] - (net.rattler[k] ? res.x[k] : c.x[k])).norm() == 0.0);
    }
    ++compared;
  }
  REQUIRE(compared == 4);
  REQUIRE(fits >= 3);
  REQUIRE(misfits >= 3);
}
