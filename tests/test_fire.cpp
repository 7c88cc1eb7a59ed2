#include <catch2/catch.hpp>
#include <cmath>

#include "helpers.hpp"
#include "jamfam/solvers/fire.hpp"
#include "jamfam/protocols/protocol.hpp"

using namespace jamfam;

TEMPLATE_TEST_CASE_SIG("FIRE: two equal particles in a unit square / cube find the centred minimum", "[fire]",
                       ((int D), D), 2, 3) {
  // Diameter above sqrt(D)/2 (0.8 disks, 0.9 spheres): the pair must overlap through its
  // 2^D images at distance sqrt(D)/2; the unique minimum (up to translation) is the centred
  // one, dx = (1/2, ..., 1/2), with V = 2^D (1/2) (1 - (sqrt(D)/2)/sigma)^2.
  Configuration<D> c;
  c.gamma = 0.0;
  c.shat = {1.0, 1.0};
  c.a = D == 2 ? 0.8 : 0.9;
  Vec<D> x0 = Vec<D>::Constant(0.3), x1 = Vec<D>::Constant(0.6);
  x0[0] = 0.1, x0[1] = 0.2, x1[0] = 0.45, x1[1] = 0.8;
  c.x = {x0, x1};
  FireParams p;
  auto r = relax(c, p, 0.15);
  REQUIRE(r.status == FireStatus::Converged);
  const double expect = 0.5 * (1 << D) * std::pow(1.0 - 0.5 * std::sqrt(double(D)) / c.a, 2);
  REQUIRE(r.energy == Approx(expect).epsilon(1e-10));
  Vec<D> d = c.x[1] - c.x[0];
  Cell<D> cell(1.0, 0.0);
  cell.wrap(d);
  for (int k = 0; k < D; ++k) REQUIRE(d[k] == Approx(0.5).margin(1e-8));
  REQUIRE(r.max_force <= std::max(p.f_tol, p.f_tol_rel * std::sqrt(r.energy / 2) / c.a));
}

TEMPLATE_TEST_CASE_SIG("FIRE: separable particles reach the energy floor", "[fire]", ((int D), D), 2, 3) {
  Configuration<D> c;
  c.shat = {1.0, 1.4};
  c.a = 0.2;
  Vec<D> x0 = Vec<D>::Constant(0.5), x1 = Vec<D>::Constant(0.5);
  x1[0] = 0.6;
  c.x = {x0, x1};
  auto r = relax(c, FireParams{}, 0.15);
  REQUIRE(r.status == FireStatus::EnergyFloor);
  REQUIRE(r.energy / 2 <= FireParams{}.energy_floor);
}

TEMPLATE_TEST_CASE_SIG("FIRE: status reports max iterations and non-finite input", "[fire]", ((int D), D), 2,
                       3) {
  auto c = test::random_cfg<D>(16, 0.1, 0.9, 3);
  FireParams p;
  p.max_iterations = 5;
  auto r = relax(c, p, 0.15);
  REQUIRE(r.status == FireStatus::MaxIterations);
  REQUIRE(r.iterations == 5);
  auto bad = test::random_cfg<D>(6, 0.1, 0.9, 3);
  bad.x[2][0] = NAN;
  auto rb = relax(bad, FireParams{}, 0.15);
  REQUIRE(rb.status == FireStatus::NonFinite);
}

TEST_CASE("FireParams validation names the bad field", "[fire][bad-input]") {
  FireParams p;
  p.dt_start = -1;
  REQUIRE_THROWS_WITH(p.validate(), Catch::Contains("dt_start"));
  FireParams q;
  q.f_dec = 1.5;
  REQUIRE_THROWS_WITH(q.validate(), Catch::Contains("f_dec"));
}

TEST_CASE("FIRE 2.0 uphill step: half step back, velocity reset, dt shrunk, mixing restarted", "[fire]") {
  // One particle in V = |x|^2 / 2 (force -x), so every update can be written out by hand.
  EnergyFn<2> fn = [](const std::vector<Vec<2>>& x, std::vector<Vec<2>>* g) {
    if (g) *g = x;
    return 0.5 * x[0].squaredNorm();
  };
  const FireParams p;
  const double t0 = 1.0;
  auto s = fire_init<2>({Vec<2>(1.0, 0.0)}, fn, p, t0);
  REQUIRE(s.f[0].x() == -1.0);
  // Moving uphill: v = (2, 0) against F = (-1, 0), P = F.v = -2.
  s.v[0] = Vec<2>(2.0, 0.0);
  s.power = -2.0, s.v2 = 4.0;
  s.alpha = 0.05, s.n_positive = 7;
  fire_step<2>(s, fn, p, t0);
  const double dt = p.dt_start * p.f_dec;  // shrunk before the half step back
  const double x_back = 1.0 - 0.5 * dt * 2.0;
  // From rest at x_back: v = dt F(x_back) (mixing keeps a v parallel to F), x += dt v.
  const double v_new = dt * (-x_back);
  REQUIRE(s.dt == dt);
  REQUIRE(s.alpha == p.alpha_start);
  REQUIRE(s.n_positive == 0);
  REQUIRE(s.v[0].x() == Approx(v_new).epsilon(1e-15));
  REQUIRE(s.x[0].x() == Approx(x_back + dt * v_new).epsilon(1e-15));
  REQUIRE(s.x[0].y() == 0.0);
  // Downhill (P > 0) keeps the velocity: no reset.
  auto d = fire_init<2>({Vec<2>(1.0, 0.0)}, fn, p, t0);
  d.v[0] = Vec<2>(-2.0, 0.0);
  d.power = 2.0, d.v2 = 4.0;
  fire_step<2>(d, fn, p, t0);
  REQUIRE(d.dt == p.dt_start);
  // v = (1 - alpha)(v + dt F) + alpha |v + dt F| F/|F|, all along -x: |v| = 2 + dt.
  REQUIRE(d.v[0].x() == Approx(-(2.0 + p.dt_start)).epsilon(1e-15));
}
