#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>

#include "helpers.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/geometry/pair_loops.hpp"
#include "jamfam/protocols/protocol.hpp"

using namespace jamfam;
using test::energy_of;

namespace {
template <int D>
std::vector<double> flat(const std::vector<Vec<D>>& v) {
  std::vector<double> f;
  for (const auto& x : v)
    for (int k = 0; k < D; ++k) f.push_back(x[k]);
  return f;
}
// Relative tolerance for quantities that are sums of O(N) terms computed two ways.
constexpr double kSameTol = 1e-12;
}  // namespace

TEMPLATE_TEST_CASE_SIG("gradient matches central finite differences, every entry", "[model][fd]",
                       ((int D), D), 2, 3) {
  for (double gamma : {0.0, 0.37, -0.8}) {
    auto c = test::random_cfg<D>(8, gamma, 0.9, 11);
    std::vector<Vec<D>> g;
    const double v = energy_of(c, &g);
    REQUIRE(v > 1e-3);  // overlapping: a nonzero gradient to compare
    double gmax = 0;
    for (const auto& gi : g) gmax = std::max(gmax, gi.cwiseAbs().maxCoeff());
    REQUIRE(gmax > 1e-2);
    for (int i = 0; i < c.N(); ++i)
      for (int k = 0; k < D; ++k) {
        auto cp = c, cm = c;
        cp.x[i][k] += test::kFdStep;
        cm.x[i][k] -= test::kFdStep;
        const double fd = (energy_of(cp) - energy_of(cm)) / (2 * test::kFdStep);
        CAPTURE(gamma, i, k);
        REQUIRE(std::abs(fd - g[i][k]) <= test::kFdTol * gmax);
      }
  }
}

TEMPLATE_TEST_CASE_SIG("sparse Hessian matches finite differences of the gradient, every entry",
                       "[model][fd]", ((int D), D), 2, 3) {
  auto c = test::random_cfg<D>(6, 0.3, 0.85, 5);
  PairList<D> pl;
  pl.build(c.cell(), c.x, c.shat, c.a, 0.0);
  const Eigen::MatrixXd H = Eigen::MatrixXd(hessian(pl, c.x, c.a));
  REQUIRE(H.cwiseAbs().maxCoeff() > 1.0);
  const int n = D * c.N();
  Eigen::MatrixXd fd(n, n);
  for (int i = 0; i < c.N(); ++i)
    for (int k = 0; k < D; ++k) {
      auto cp = c, cm = c;
      cp.x[i][k] += test::kFdStep;
      cm.x[i][k] -= test::kFdStep;
      std::vector<Vec<D>> gp, gm;
      energy_gradient(pl, cp.x, c.a, &gp);  // same pair list: displacements << skin 0 are fine
      energy_gradient(pl, cm.x, c.a, &gm);
      const auto fp = flat<D>(gp), fm = flat<D>(gm);
      for (int r = 0; r < n; ++r) fd(r, D * i + k) = (fp[r] - fm[r]) / (2 * test::kFdStep);
    }
  REQUIRE((fd - H).cwiseAbs().maxCoeff() <= test::kFdTol * H.cwiseAbs().maxCoeff() * 10);
  REQUIRE((H - H.transpose()).cwiseAbs().maxCoeff() < 1e-12);
}

TEMPLATE_TEST_CASE_SIG("Hessian near contact (r -> sigma): finite differences of the gradient", "[model][fd]",
                       ((int D), D), 2, 3) {
  // Two particles overlapping by 1e-4 of sigma: the Hessian's pre-stress term V'/r is tiny
  // there and the stiffness term dominates; FD steps of 1e-9 stay inside the contact.
  Configuration<D> c;
  c.shat = {1.0, 1.4};
  c.a = 0.25;
  const double sigma = c.a * 1.2;
  Vec<D> x0 = Vec<D>::Constant(0.35), e = Vec<D>::Zero();
  x0[0] = 0.3, x0[1] = 0.4;
  e[0] = 0.6, e[1] = 0.8;
  if constexpr (D == 3) e = Vec<D>(0.48, 0.64, 0.6);  // unit, with a z component
  c.x = {x0, x0 + sigma * (1 - 1e-4) * e};
  PairList<D> pl;
  pl.build(c.cell(), c.x, c.shat, c.a, 0.0);
  const Eigen::MatrixXd H = Eigen::MatrixXd(hessian(pl, c.x, c.a));
  REQUIRE(H.cwiseAbs().maxCoeff() > 1.0);
  const double h = 1e-9;
  for (int i = 0; i < 2; ++i)
    for (int k = 0; k < D; ++k) {
      auto xp = c.x, xm = c.x;
      xp[i][k] += h;
      xm[i][k] -= h;
      std::vector<Vec<D>> gp, gm;
      energy_gradient(pl, xp, c.a, &gp);
      energy_gradient(pl, xm, c.a, &gm);
      for (int j = 0; j < 2; ++j)
        for (int l = 0; l < D; ++l)
          REQUIRE((gp[j][l] - gm[j][l]) / (2 * h) ==
                  Approx(H(D * j + l, D * i + k)).margin(1e-5 * H.cwiseAbs().maxCoeff()));
    }
}

TEST_CASE("pair law near contact r -> sigma: derivatives by finite differences", "[model][fd]") {
  const double sigma = 0.3;
  for (double r : {0.5 * sigma, sigma * (1 - 1e-2), sigma * (1 - 1e-4)}) {
    const double h = std::min(1e-7, 0.1 * (sigma - r));
    const auto d = HarmonicPair::eval(r, sigma);
    REQUIRE(d.dv < 0);  // repulsive
    const double fd1 = (HarmonicPair::eval(r + h, sigma).v - HarmonicPair::eval(r - h, sigma).v) / (2 * h);
    const double fd2 = (HarmonicPair::eval(r + h, sigma).dv - HarmonicPair::eval(r - h, sigma).dv) / (2 * h);
    REQUIRE(fd1 == Approx(d.dv).epsilon(1e-5));
    REQUIRE(fd2 == Approx(d.d2v).epsilon(1e-5));
  }
  const auto out = HarmonicPair::eval(sigma, sigma);
  REQUIRE(out.v == 0.0);
  REQUIRE(out.dv == 0.0);
}

TEMPLATE_TEST_CASE_SIG("energy invariances: translation, relabelling, lattice shift, period, mirror",
                       "[model][invariance]", ((int D), D), 2, 3) {
  for (double gamma : {0.0, 0.3, 0.5, -0.4}) {
    auto c = test::random_cfg<D>(8, gamma, 0.85, 21);
    const double v0 = energy_of(c);
    REQUIRE(v0 > 1e-3);
    const Cell<D> cell = c.cell();
    CAPTURE(gamma);
    {  // global translation
      auto t = c;
      Vec<D> shift;
      for (int k = 0; k < D; ++k) shift[k] = 0.123 + 0.1 * k;
      for (auto& x : t.x) x += shift;
      REQUIRE(energy_of(t) == Approx(v0).epsilon(kSameTol));
    }
    {  // relabelling within a species: reverse the small ones, rotate the large ones
      auto t = c;
      const int h = c.N() / 2;
      for (int k = 0; k < h; ++k) t.x[k] = c.x[h - 1 - k];
      for (int k = 0; k < h; ++k) t.x[h + k] = c.x[h + (k + 1) % h];
      REQUIRE(energy_of(t) == Approx(v0).epsilon(kSameTol));
    }
    {  // one particle by a lattice vector
      auto t = c;
      IVec<D> n{};
      n[0] = 2;
      n[1] = -3;
      t.x[3] += cell.lattice(n);
      REQUIRE(energy_of(t) == Approx(v0).epsilon(kSameTol));
    }
    {  // gamma -> gamma + 1: the same lattice
      auto t = c;
      t.gamma = gamma + 1.0;
      REQUIRE(energy_of(t) == Approx(v0).epsilon(kSameTol));
      t.gamma = gamma - 2.0;
      REQUIRE(energy_of(t) == Approx(v0).epsilon(kSameTol));
    }
    {  // mirror x -> -x with gamma -> -gamma
      auto t = c;
      t.gamma = -gamma;
      for (auto& x : t.x) x[0] = -x[0];
      REQUIRE(energy_of(t) == Approx(v0).epsilon(kSameTol));
    }
  }
}

TEMPLATE_TEST_CASE_SIG("virial stress: Sigma_xy = -(1/L^D) dV/dgamma and P = a dV/da / (D L^D)",
                       "[model][fd]", ((int D), D), 2, 3) {
  auto c = test::random_cfg<D>(8, 0.2, 0.85, 4);
  PairList<D> pl;
  pl.build(c.cell(), c.x, c.shat, c.a, 0.0);
  const Mat<D> S = virial_stress(c.cell(), pl, c.x, c.a);
  REQUIRE(S.trace() > 1e-3);
  // dV/dgamma at fixed affine coordinates s (x = h(gamma) s).
  auto at_gamma = [&](double g) {
    auto t = c;
    const Cell<D> c0 = c.cell(), c1(c.L, g);
    for (auto& x : t.x) x = c1.to_cartesian(c0.to_affine(x));
    t.gamma = g;
    return energy_of(t);
  };
  const double h = 1e-6;
  const double dvdg = (at_gamma(c.gamma + h) - at_gamma(c.gamma - h)) / (2 * h);
  REQUIRE(S(0, 1) == Approx(-dvdg / c.cell().volume()).epsilon(1e-6));
  auto at_a = [&](double a) {
    auto t = c;
    t.a = a;
    return energy_of(t);
  };
  const double dvda = (at_a(c.a * (1 + h)) - at_a(c.a * (1 - h))) / (2 * h * c.a);
  const auto inv = stress_invariants<D>(S);
  REQUIRE(inv.pressure == Approx(c.a * dvda / (D * c.cell().volume())).epsilon(1e-6));
  REQUIRE(inv.tau >= 0);
}

TEST_CASE("bidisperse mixture: N odd or < 2 is rejected; phi and a are inverse", "[model][bad-input]") {
  REQUIRE_THROWS_AS(bidisperse_shat(7), InvalidArgument);
  REQUIRE_THROWS_AS(bidisperse_shat(0), InvalidArgument);
  auto s = bidisperse_shat(6);
  REQUIRE(s == std::vector<double>{1, 1, 1, 1.4, 1.4, 1.4});
  for (int D : {2, 3}) {
    const double a = scale_for_phi(D, s, 0.77, 1.0);
    REQUIRE(packing_fraction(D, s, a, 1.0) == Approx(0.77).epsilon(1e-14));
  }
  // 2D: N = 6 at phi = 0.77 -> large disks ~0.47 L (the figure).
  REQUIRE(1.4 * scale_for_phi(2, s, 0.77, 1.0) == Approx(0.466).margin(0.005));
}

// PairList::stale (the fast path, four running maxima) against its rule written out per particle,
// and the guarantee it stands for: while it says fresh, every pair in contact is in the list.
TEMPLATE_TEST_CASE_SIG(
    "pair list: stale exactly when a particle moved half the skin; fresh lists hold every contact",
    "[model][cell]", ((int D), D), 2, 3) {
  for (int N : {6, 8, 10, 34}) {  // N mod 4 = 2, 0, 2, 2: the tail after the blocks of four
    auto c = test::random_cfg<D>(N, 0.3, 0.8, 5 + N);
    const double skin = 0.1 * c.a;
    PairList<D> pl;
    pl.build(c.cell(), c.x, c.shat, c.a, skin);
    REQUIRE_FALSE(pl.stale(c.x, c.a));
    Rng rng(N);
    for (int k = 0; k < N; ++k) {
      Vec<D> u;
      for (int d = 0; d < D; ++d) u[d] = rng.uniform() - 0.5;
      u.normalize();
      for (double f : {1.0 - 1e-6, 1.0 + 1e-6}) {
        auto x = c.x;
        x[k] += 0.5 * skin * f * u;
        double d2 = 0.0;  // the rule, one particle at a time
        for (int q = 0; q < N; ++q) d2 = std::max(d2, (x[q] - c.x[q]).squaredNorm());
        CAPTURE(N, k, f);
        REQUIRE(pl.stale(x, c.a) == (2.0 * std::sqrt(d2) >= skin));
        REQUIRE(pl.stale(x, c.a) == (f > 1.0));
        if (pl.stale(x, c.a)) continue;
        auto moved = c;
        moved.x = x;
        PairList<D> exact;
        exact.build(moved.cell(), x, c.shat, c.a, 0.0);
        for (const auto& e : exact.pairs) {
          const bool listed = std::any_of(pl.pairs.begin(), pl.pairs.end(), [&](const auto& p) {
            return p.i == e.i && p.j == e.j && p.image == e.image;
          });
          CAPTURE(e.i, e.j);
          REQUIRE(listed);
        }
      }
    }
    // Growth of the diameters counts against the skin too.
    REQUIRE_FALSE(pl.stale(c.x, c.a + 0.99 * skin / pl.shat_max));
    REQUIRE(pl.stale(c.x, c.a + 1.01 * skin / pl.shat_max));
  }
}

namespace {
// Bitwise equality of doubles (== would call -0.0 and +0.0 equal).
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same_bits(const std::vector<Vec<2>>& a, const std::vector<Vec<2>>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec<2>)) == 0;
}
// Restores the process-wide kernel choice when a test ends (a failed REQUIRE included).
struct KernelChoice {
  PairKernel saved = pair_kernel();
  ~KernelChoice() { use_pair_kernel(saved); }
};
}  // namespace

// The AVX2 kernel's promise is the scalar loop's bits (protocol 1 is chaotic at round-off:
// results/bench/protocol1_sensitivity.txt), not closeness: compared bit for bit.
TEST_CASE("AVX2 pair kernel returns the scalar loop's bits", "[model][kernel]") {
  if (!pair_kernel_available(PairKernel::Avx2)) {
    WARN("this CPU has no AVX2: the kernel is not used here, nothing to compare");
    REQUIRE_THROWS_AS(use_pair_kernel(PairKernel::Avx2), InvalidArgument);
    return;
  }
  REQUIRE(pair_kernel() == PairKernel::Avx2);  // the default where the CPU has it
  int lists = 0, self_pairs = 0, empty = 0, tails[4] = {0, 0, 0, 0};
  for (int N : {2, 4, 6, 8, 16, 32, 64})
    for (double gamma : {0.0, 0.37, -0.8})
      // 1.5 at N = 2: a large disk overlaps its own image; 0.02: lists with no pair at all
      for (double phi : {0.02, 0.5, 0.9, 1.5})
        for (std::uint64_t seed = 1; seed <= 3; ++seed) {
          const auto c = test::random_cfg<2>(N, gamma, phi, seed * 100 + N);
          PairList<2> pl;
          pl.build(c.cell(), c.x, c.shat, c.a, 0.15 * c.a);
          REQUIRE(energy_gradient_uses_avx2(pl, c.x));  // what energy_gradient runs
          std::vector<Vec<2>> g0, g1;
          const double v0 = energy_gradient_scalar<2, HarmonicPair>(pl, c.x, c.a, &g0);
          const double v1 = energy_gradient_harmonic2_avx2(pl, c.x, c.a, &g1);
          CAPTURE(N, gamma, phi, seed, pl.size());
          REQUIRE(same_bits(v0, v1));
          REQUIRE(same_bits(g0, g1));
          REQUIRE(same_bits(v0, energy_gradient_harmonic2_avx2(pl, c.x, c.a, nullptr)));
          ++lists, ++tails[pl.size() % 4], empty += pl.size() == 0;
          for (const auto& p : pl.pairs) self_pairs += p.i == p.j;
        }
  // The cases the kernel treats apart were met: every tail length, self-image pairs.
  CAPTURE(lists, self_pairs, empty, tails[0], tails[1], tails[2], tails[3]);
  REQUIRE(self_pairs > 0);
  REQUIRE(empty > 0);
  REQUIRE(std::all_of(std::begin(tails), std::end(tails), [](int t) { return t > 0; }));
}

TEST_CASE("AVX2 pair kernel: NaN spreads as in the scalar loop; a list changed in place falls back",
          "[model][kernel]") {
  if (!pair_kernel_available(PairKernel::Avx2)) {
    WARN("this CPU has no AVX2: nothing to compare");
    return;
  }
  const auto c = test::random_cfg<2>(16, 0.2, 0.9, 7);
  PairList<2> pl;
  pl.build(c.cell(), c.x, c.shat, c.a, 0.15 * c.a);
  {
    auto x = c.x;
    x[3][1] = NAN;  // a NaN separation is an overlap for the scalar test r2 >= sigma^2 (false)
    std::vector<Vec<2>> g0, g1;
    const double v0 = energy_gradient_scalar<2, HarmonicPair>(pl, x, c.a, &g0);
    const double v1 = energy_gradient_harmonic2_avx2(pl, x, c.a, &g1);
    REQUIRE(std::isnan(v0));
    REQUIRE(std::isnan(v1));
    for (std::size_t k = 0; k < g0.size(); ++k) {
      CAPTURE(k);
      for (int d = 0; d < 2; ++d) {
        REQUIRE(std::isnan(g0[k][d]) == std::isnan(g1[k][d]));
        if (!std::isnan(g0[k][d])) REQUIRE(same_bits(g0[k][d], g1[k][d]));
      }
    }
  }
  // erase_if re-indexes: the kernel still runs, with the scalar loop's bits.
  const auto keep_half = [](const ListedPair<2>& q) { return (q.i + q.j) % 2 == 0; };
  PairList<2> erased = pl;
  erased.erase_if(keep_half);
  REQUIRE(erased.size() < pl.size());
  REQUIRE(erased.indexed_pairs == erased.size());
  std::vector<Vec<2>> g0, g1, g2;
  const double v0 = energy_gradient_scalar<2, HarmonicPair>(erased, c.x, c.a, &g0);
  REQUIRE(same_bits(v0, energy_gradient_harmonic2_avx2(erased, c.x, c.a, &g1)));
  REQUIRE(same_bits(g0, g1));
  // Pairs removed behind the index's back: energy_gradient must not read a stale index, and
  // the kernel itself refuses it.
  PairList<2> raw = pl;
  std::erase_if(raw.pairs, keep_half);
  REQUIRE_FALSE(energy_gradient_uses_avx2(raw, c.x));
  REQUIRE(same_bits(v0, energy_gradient<2>(raw, c.x, c.a, &g2)));
  REQUIRE(same_bits(g0, g2));
  REQUIRE_THROWS_AS(energy_gradient_harmonic2_avx2(raw, c.x, c.a, &g2), InvalidArgument);
  // Pairs changed in place (same size): index() brings the index back to them.
  PairList<2> moved = pl;
  std::reverse(moved.pairs.begin(), moved.pairs.end());
  moved.index();
  REQUIRE(same_bits(energy_gradient_scalar<2, HarmonicPair>(moved, c.x, c.a, &g0),
                    energy_gradient_harmonic2_avx2(moved, c.x, c.a, &g1)));
  REQUIRE(same_bits(g0, g1));
  // An odd particle count (the kernel sums two particles per register): 5 disks.
  const Cell<2> cell(1.0, 0.3);
  std::vector<Vec<2>> x5;
  Rng rng(5);
  for (int k = 0; k < 5; ++k) x5.push_back(cell.to_cartesian(Vec<2>(rng.uniform(), rng.uniform())));
  const std::vector<double> shat5{1.0, 1.0, 1.4, 1.4, 1.4};
  PairList<2> pl5;
  pl5.build(cell, x5, shat5, 0.45, 0.05);
  REQUIRE(pl5.size() > 0);
  const double v5 = energy_gradient_scalar<2, HarmonicPair>(pl5, x5, 0.45, &g0);
  REQUIRE(v5 > 0.0);
  REQUIRE(same_bits(v5, energy_gradient_harmonic2_avx2(pl5, x5, 0.45, &g1)));
  REQUIRE(same_bits(g0, g1));
}

TEST_CASE("pair kernel choice: scalar and AVX2 give one protocol-1 packing, bit for bit", "[model][kernel]") {
  if (!pair_kernel_available(PairKernel::Avx2)) {
    WARN("this CPU has no AVX2: nothing to compare");
    return;
  }
  const KernelChoice restore;
  for (int N : {6, 16}) {
    use_pair_kernel(PairKernel::Scalar);
    const auto a = protocol1<2>(N, 0.1, 3, Protocol1Params{});
    use_pair_kernel(PairKernel::Avx2);
    const auto b = protocol1<2>(N, 0.1, 3, Protocol1Params{});
    CAPTURE(N);
    REQUIRE(a.certified);
    REQUIRE(a.fire_iterations == b.fire_iterations);
    // FIRE's last minimum (round-off shows here; Newton's onset may absorb it) and the onset.
    REQUIRE(same_bits(a.v_fire, b.v_fire));
    REQUIRE(same_bits(a.fire_packing.x, b.fire_packing.x));
    REQUIRE(same_bits(a.onset.phi, b.onset.phi));
    REQUIRE(same_bits(a.onset.cfg.x, b.onset.cfg.x));
  }
}
