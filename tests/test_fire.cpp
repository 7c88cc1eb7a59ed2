#include <catch2/catch.hpp>
#include <cmath>

#include "helpers.hpp"
#include "jamfam/fire.hpp"
#include "jamfam/protocol.hpp"

using namespace jamfam;

TEST_CASE("FIRE: two equal disks in a unit square find the centred-square minimum", "[fire]") {
  // Diameter 0.8 > 1/sqrt(2): the pair must overlap through its 4 images at distance
  // sqrt(1/2); the unique minimum (up to translation) is dx = (1/2, 1/2) with
  // V = 4 * (1/2) (1 - sqrt(1/2)/0.8)^2.
  Configuration<2> c;
  c.gamma = 0.0;
  c.shat = {1.0, 1.0};
  c.a = 0.8;
  c.x = {Vec<2>(0.1, 0.2), Vec<2>(0.45, 0.8)};
  FireParams p;
  auto r = relax(c, p, 0.15);
  REQUIRE(r.status == FireStatus::Converged);
  const double expect = 2.0 * std::pow(1.0 - std::sqrt(0.5) / 0.8, 2);
  REQUIRE(r.energy == Approx(expect).epsilon(1e-10));
  Vec<2> d = c.x[1] - c.x[0];
  Cell<2> cell(1.0, 0.0);
  cell.wrap(d);
  REQUIRE(d[0] == Approx(0.5).margin(1e-8));
  REQUIRE(d[1] == Approx(0.5).margin(1e-8));
  REQUIRE(r.max_force <= std::max(p.f_tol, p.f_tol_rel * std::sqrt(r.energy / 2) / c.a));
}

TEST_CASE("FIRE: separable disks reach the energy floor", "[fire]") {
  Configuration<2> c;
  c.shat = {1.0, 1.4};
  c.a = 0.2;
  c.x = {Vec<2>(0.5, 0.5), Vec<2>(0.6, 0.5)};
  auto r = relax(c, FireParams{}, 0.15);
  REQUIRE(r.status == FireStatus::EnergyFloor);
  REQUIRE(r.energy / 2 <= FireParams{}.energy_floor);
}

TEST_CASE("FIRE: status reports max iterations and non-finite input", "[fire]") {
  auto c = test::random_cfg<2>(16, 0.1, 0.9, 3);
  FireParams p;
  p.max_iterations = 5;
  auto r = relax(c, p, 0.15);
  REQUIRE(r.status == FireStatus::MaxIterations);
  REQUIRE(r.iterations == 5);
  auto bad = test::random_cfg<2>(6, 0.1, 0.9, 3);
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
