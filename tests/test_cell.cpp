#include <algorithm>
#include <catch2/catch.hpp>
#include <set>

#include "helpers.hpp"
#include "jamfam/geometry/cell.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/geometry/power_pairs.hpp"
#include "jamfam/protocols/protocol.hpp"

using namespace jamfam;

namespace {
// Brute force: every lattice vector with |n_k| <= 6 (far more than any cutoff < 2L needs).
template <int D>
std::set<std::tuple<int, int, std::array<int, D>>> brute_pairs(const Cell<D>& cell,
                                                               const std::vector<Vec<D>>& x, double rc) {
  std::set<std::tuple<int, int, std::array<int, D>>> out;
  const int R = 6;
  const int n = static_cast<int>(x.size());
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j) {
      std::array<int, D> m{};
      std::function<void(int)> rec = [&](int k) {
        if (k == D) {
          if (i == j) {
            bool zero = true, pos = false;
            for (int q = D - 1; q >= 0; --q)
              if (m[q] != 0) {
                zero = false;
                pos = m[q] > 0;
                break;
              }
            if (zero || !pos) return;
          }
          if ((x[j] - x[i] + cell.lattice(m)).norm() < rc) out.insert({i, j, m});
          return;
        }
        for (int v = -R; v <= R; ++v) {
          m[k] = v;
          rec(k + 1);
        }
      };
      rec(0);
    }
  return out;
}
}  // namespace

TEMPLATE_TEST_CASE_SIG("all_image_pairs finds exactly the brute-force image pairs", "[cell]", ((int D), D), 2,
                       3) {
  for (double gamma : {0.0, 0.3, 0.5, 0.9, -0.4, 7.0 /* with pure shear below */}) {
    for (int N : {2, 6}) {
      // N = 6 at phi 0.8: large disks ~0.47 L wide; cutoff = the largest diameter + skin.
      auto cfg = test::random_cfg<D>(N, gamma == 7.0 ? 0.0 : gamma, 0.8, 7 + N);
      if (gamma == 7.0) cfg.pure = 1.5;  // protocol 3's cell: sides 2.5 L and 0.4 L
      const double rc = cfg.a * 1.4 * 1.3;
      Cell<D> cell = cfg.cell();
      auto fast = all_image_pairs<D>(cell, cfg.x, [&](int, int) { return rc; });
      std::set<std::tuple<int, int, std::array<int, D>>> got;
      for (const auto& p : fast) {
        got.insert({p.i, p.j, p.n});
        REQUIRE((p.r - (cfg.x[p.j] - cfg.x[p.i] + cell.lattice(p.n))).norm() < 1e-14);
      }
      CAPTURE(gamma, N);
      REQUIRE(got.size() == fast.size());  // no duplicates
      REQUIRE(got == brute_pairs<D>(cell, cfg.x, rc));
      REQUIRE(!got.empty());
    }
  }
}

TEMPLATE_TEST_CASE_SIG("multiple images of one pair at gamma = 0.5 are all found", "[cell]", ((int D), D), 2,
                       3) {
  // Two large particles 0.47 L wide one above the other at distance L/2: at gamma = 0.5 the
  // pair touches through n = (0,0) and n = (0,-1) shifted by the tilt; a minimum image
  // would keep one. (3D: both at the same z, so n3 = 0.)
  Cell<D> cell(1.0, 0.5);
  Vec<D> a = Vec<D>::Constant(0.4), b = Vec<D>::Constant(0.4);
  a[0] = 0.25, a[1] = 0.25, b[0] = 0.5, b[1] = 0.75;
  std::vector<Vec<D>> x{a, b};
  auto pairs = all_image_pairs<D>(cell, x, [](int i, int j) { return i == j ? 0.0 : 0.6; });
  std::set<std::array<int, D>> imgs;
  for (const auto& p : pairs)
    if (p.i != p.j) imgs.insert(p.n);
  // r = (0.25, 0.5) + n1 (1,0) + n2 (0.5,1): |r| < 0.6 for (0,0) and (0,-1) -> (-0.25,-0.5).
  std::array<int, D> n00{}, n0m{};
  n0m[1] = -1;
  REQUIRE(imgs == std::set<std::array<int, D>>{n00, n0m});
}

TEMPLATE_TEST_CASE_SIG("wrap puts points in the cell and returns the lattice shift", "[cell]", ((int D), D),
                       2, 3) {
  for (double gamma : {0.0, 0.5, -0.4, 2.7}) {
    Cell<D> cell(1.0, gamma);
    jamfam::Rng rng(3);
    for (int k = 0; k < 100; ++k) {
      Vec<D> x;
      for (int d = 0; d < D; ++d) x[d] = 10 * rng.uniform() - 5;
      Vec<D> w = x;
      auto m = cell.wrap(w);
      const Vec<D> s = cell.to_affine(w);
      REQUIRE(s.minCoeff() >= 0.0);
      REQUIRE(s.maxCoeff() < 1.0);
      REQUIRE((w + cell.lattice(m) - x).norm() < 1e-12);
    }
  }
}

TEST_CASE("Cell rejects non-finite strain and bad L", "[cell][bad-input]") {
  REQUIRE_THROWS_AS(Cell<2>(1.0, NAN), InvalidArgument);
  REQUIRE_THROWS_AS(Cell<2>(1.0, INFINITY), InvalidArgument);
  REQUIRE_THROWS_AS(Cell<2>(0.0, 0.1), InvalidArgument);
  REQUIRE_THROWS_AS(Cell<3>(-1.0, 0.1), InvalidArgument);
  REQUIRE_THROWS_AS(Cell<2>(1.0, 0.0, -0.5), InvalidArgument);
  REQUIRE_THROWS_AS(Cell<2>(1.0, 0.0, NAN), InvalidArgument);
}

TEMPLATE_TEST_CASE_SIG("cell list finds exactly the pairs of the all-images search (N up to 1024)", "[cell]",
                       ((int D), D), 2, 3) {
  struct Case {
    int N;
    double gamma, pure;
    bool binned;  // the grid has >= 3 bins along every direction: the cell list itself runs
  };
  // 3D needs N ~ 1000 for three bins of ~1.1 large diameters along each side (N = 128 has
  // 3.5 of them along a side, so any tilt drops x below 3 bins and takes the fallback).
  const std::vector<Case> cases =
      D == 2 ? std::vector<Case>{{512, 0.0, 0, true},   {512, 0.3, 0, true},   {512, 0.5, 0, true},
                                 {512, 0.9, 0, true},   {128, -0.4, 0, true},  {128, 2.7, 0, true},
                                 {6, 0.5, 0, false},    {512, 0.0, 0.7, true}, {512, 0.0, 3.0, true},
                                 {128, 0.0, -0.3, true}}
             : std::vector<Case>{{1024, 0.0, 0, true}, {1024, 0.3, 0, true},   {1024, -0.45, 0, true},
                                 {1024, 2.7, 0, true}, {1024, 0.0, 0.3, true}, {128, 0.3, 0, false}};
  for (const Case c : cases) {
    auto cfg = test::random_cfg<D>(c.N, c.gamma, D == 2 ? 0.8 : 0.6, 3 + c.N);
    cfg.pure = c.pure;  // protocol 3's rectangular cell (bins differ along x and y)
    const Cell<D> cell = cfg.cell();
    auto rc = [&](int i, int j) { return cfg.a * 0.5 * (cfg.shat[i] + cfg.shat[j]) * 1.1; };
    const double rmax = cfg.a * 1.4 * 1.1;
    std::set<std::tuple<int, int, std::array<int, D>>> a, b;
    for (const auto& p : all_image_pairs<D>(cell, cfg.x, rc)) a.insert({p.i, p.j, p.n});
    const auto grid = cell_list_grid<D>(cell, rmax);
    CAPTURE(c.N, c.gamma, c.pure, grid);
    REQUIRE((*std::min_element(grid.begin(), grid.end()) >= 3) == c.binned);
    const auto cl = cell_list_pairs<D>(cell, cfg.x, rc, rmax);
    for (const auto& p : cl) b.insert({p.i, p.j, p.n});
    REQUIRE(cl.size() == b.size());  // no duplicates
    REQUIRE(a == b);
    REQUIRE(a.size() > static_cast<std::size_t>(c.N));
  }
}

TEMPLATE_TEST_CASE_SIG("pure-shear cell: sides L (1 + e) and L/(1 + e), volume L^D", "[cell]", ((int D), D),
                       2, 3) {
  const Cell<D> c(2.0, 0.0, 0.25);
  REQUIRE(c.h()(0, 0) == Approx(2.5));
  REQUIRE(c.h()(1, 1) == Approx(1.6));
  REQUIRE(c.h().determinant() == Approx(c.volume()));
  REQUIRE(c.volume() == Approx(std::pow(2.0, D)));
}

TEST_CASE("power triangulation edges hold every contact of exact packings, any gamma", "[cell][cgal]") {
  int checked = 0;
  for (double gamma : {0.0, 0.3, 0.5, -0.45}) {
    for (int N : {16, 64}) {
      const auto r = protocol1<2>(N, gamma, 5, Protocol1Params{});
      if (!r.certified) continue;
      const auto& c = r.onset.cfg;
      std::vector<double> rad;
      for (double s : c.shat) rad.push_back(0.5 * c.a * s);
      std::set<std::tuple<int, int, std::array<int, 2>>> edges;
      const Cell<2> cell = c.cell();
      for (const auto& p : power_triangulation_pairs(cell, c.x, rad)) {
        edges.insert({p.i, p.j, p.n});
        REQUIRE((p.r - (c.x[p.j] - c.x[p.i] + cell.lattice(p.n))).norm() < 1e-14);
      }
      // Every contact (and every pair within 1e-9 of touching) is an edge.
      auto touch = [&](int i, int j) { return c.a * 0.5 * (c.shat[i] + c.shat[j]) * (1 + 1e-9); };
      int contacts = 0;
      for (const auto& p : all_image_pairs<2>(cell, c.x, touch)) {
        CAPTURE(gamma, N, p.i, p.j);
        REQUIRE(edges.count({p.i, p.j, p.n}) == 1);
        ++contacts;
      }
      REQUIRE(contacts == static_cast<int>(r.onset.net.contacts.size()));  // rattlers settled apart
      // A triangulation of N points on a torus has 3N edges.
      REQUIRE(edges.size() == static_cast<std::size_t>(3 * N));
      ++checked;
    }
  }
  REQUIRE(checked >= 6);
}
