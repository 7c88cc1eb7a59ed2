// Opt-in benchmark (issue 19): how much an explicit-SIMD pair loop can gain while keeping every
// bit, i.e. protocol 1's trajectories (results/bench/protocol1_sensitivity.txt: a round-off
// change moves ~5% of N = 32 seeds to another packing).
//
// The 2D harmonic energy + gradient over a PairList, timed on the configurations protocol 1
// hands to Newton (seeds 0..S-1, gamma 0.1), four ways:
//   scalar     jamfam's energy_gradient_scalar (the reference);
//   ordered    AVX2 per-pair arithmetic, four pairs per instruction, every sum in pair order
//              (grad[i] of a run of pairs with the same i carried in registers);
//   incidence  the library's kernel (pair_kernel_avx2.cpp): AVX2 per-pair arithmetic into an
//              array of pair forces, then each particle's gradient summed over its own pairs
//              in pair order through the pair list's incidence index;
//   unordered  AVX2 per-pair arithmetic with the sums in vector lanes (another order: NOT
//              bit-identical, the bound on what SIMD gives if the order were free).
// "ordered" and "incidence" must return the scalar loop's bits (checked; exit 1 otherwise).
// Each IEEE add, mul, div and sqrt rounds the same per lane as in scalar code; target("avx2")
// has no FMA, so nothing is contracted.
//
// Usage: bench_pair_sums [seeds=20] [N ...=6 16 32]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "jamfam/geometry/model.hpp"
#include "jamfam/geometry/pair_loops.hpp"
#include "jamfam/protocols/protocol.hpp"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define BENCH_AVX2 1
#endif

#include "bench_util.hpp"

using namespace jamfam;

#ifdef BENCH_AVX2
namespace {
using Grad = std::vector<Vec<2>>;

// Four 2-vectors at p0..p3 as (x0, x1, x2, x3) and (y0, y1, y2, y3).
__attribute__((target("avx2"))) inline void split(const double* p0, const double* p1, const double* p2,
                                                  const double* p3, __m256d& vx, __m256d& vy) {
  const __m256d e = _mm256_set_m128d(_mm_loadu_pd(p2), _mm_loadu_pd(p0));
  const __m256d o = _mm256_set_m128d(_mm_loadu_pd(p3), _mm_loadu_pd(p1));
  vx = _mm256_unpacklo_pd(e, o), vy = _mm256_unpackhi_pd(e, o);
}
struct Lanes {
  __m256d rx, ry, keep, e, dvr;
};
// Pairs q[0..3]: r, the overlap mask (the scalar loop skips r2 >= sigma^2; a NaN is kept),
// V and (dV/dr)/r per lane, in HarmonicPair::eval_inv's order.
__attribute__((target("avx2"))) inline Lanes four_pairs(const ListedPair<2>* q, const double* xp, double a,
                                                        double inv_a) {
  __m256d xix, xiy, xjx, xjy, sx, sy;
  split(xp + 2 * q[0].i, xp + 2 * q[1].i, xp + 2 * q[2].i, xp + 2 * q[3].i, xix, xiy);
  split(xp + 2 * q[0].j, xp + 2 * q[1].j, xp + 2 * q[2].j, xp + 2 * q[3].j, xjx, xjy);
  split(q[0].shift.data(), q[1].shift.data(), q[2].shift.data(), q[3].shift.data(), sx, sy);
  const __m256d shat = _mm256_set_pd(q[3].shat_ij, q[2].shat_ij, q[1].shat_ij, q[0].shat_ij);
  const __m256d ishat = _mm256_set_pd(q[3].inv_shat_ij, q[2].inv_shat_ij, q[1].inv_shat_ij, q[0].inv_shat_ij);
  Lanes o;
  o.rx = _mm256_add_pd(_mm256_sub_pd(xjx, xix), sx);
  o.ry = _mm256_add_pd(_mm256_sub_pd(xjy, xiy), sy);
  const __m256d r2 = _mm256_add_pd(_mm256_mul_pd(o.rx, o.rx), _mm256_mul_pd(o.ry, o.ry));
  const __m256d sigma = _mm256_mul_pd(_mm256_set1_pd(a), shat);
  o.keep = _mm256_cmp_pd(r2, _mm256_mul_pd(sigma, sigma), _CMP_NGE_UQ);
  const __m256d rn = _mm256_sqrt_pd(r2);
  const __m256d inv_sigma = _mm256_mul_pd(_mm256_set1_pd(inv_a), ishat);
  const __m256d xi = _mm256_sub_pd(_mm256_set1_pd(1.0), _mm256_mul_pd(rn, inv_sigma));
  o.e = _mm256_and_pd(_mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(0.5), xi), xi), o.keep);
  o.dvr = _mm256_div_pd(_mm256_mul_pd(_mm256_xor_pd(xi, _mm256_set1_pd(-0.0)), inv_sigma), rn);
  return o;
}
// The scalar loop's body for one pair (the tail of a list).
inline void one_pair(const ListedPair<2>& q, const Grad& x, double a, double inv_a, double& v, double* gp) {
  const Vec<2> r = x[q.j] - x[q.i] + q.shift;
  const double sigma = a * q.shat_ij, r2 = r.squaredNorm();
  if (r2 >= sigma * sigma) return;
  const auto d = HarmonicPair::eval_inv(std::sqrt(r2), inv_a * q.inv_shat_ij);
  v += d.v;
  if (q.i == q.j) return;
  const double gx = d.dv_over_r * r[0], gy = d.dv_over_r * r[1];
  gp[2 * q.j] += gx, gp[2 * q.j + 1] += gy;
  gp[2 * q.i] -= gx, gp[2 * q.i + 1] -= gy;
}

// Skipped lanes add +0.0: V and the gradient start at +0.0 and never become -0.0 by adding or
// subtracting (round to nearest), so +0.0 leaves them unchanged.
__attribute__((target("avx2"))) double ordered(const PairList<2>& pl, const Grad& x, double a, Grad& grad) {
  grad.assign(x.size(), Vec<2>::Zero());
  const double inv_a = 1.0 / a, *xp = x.data()->data();
  double* gp = grad.data()->data();
  const ListedPair<2>* q = pl.pairs.data();
  const std::size_t n = pl.size();
  int ci = -1;  // grad[ci] lives in (cx, cy) while consecutive pairs share i = ci
  double cx = 0.0, cy = 0.0, v = 0.0;
  auto carry = [&](int i) {
    if (ci >= 0) gp[2 * ci] = cx, gp[2 * ci + 1] = cy;
    ci = i;
    if (i >= 0) cx = gp[2 * i], cy = gp[2 * i + 1];
  };
  alignas(32) double vv[4], gx[4], gy[4];
  std::size_t k = 0;
  for (; k + 4 <= n; k += 4, q += 4) {
    const Lanes o = four_pairs(q, xp, a, inv_a);
    if (_mm256_movemask_pd(o.keep) == 0) continue;
    _mm256_store_pd(vv, o.e);
    _mm256_store_pd(gx, _mm256_and_pd(_mm256_mul_pd(o.dvr, o.rx), o.keep));
    _mm256_store_pd(gy, _mm256_and_pd(_mm256_mul_pd(o.dvr, o.ry), o.keep));
    for (int l = 0; l < 4; ++l) {
      v += vv[l];
      const int i = q[l].i, j = q[l].j;
      if (i == j) continue;
      if (i != ci) carry(i);
      cx -= gx[l], cy -= gy[l];
      gp[2 * j] += gx[l], gp[2 * j + 1] += gy[l];
    }
  }
  carry(-1);
  for (; k < n; ++k, ++q) {
    one_pair(*q, x, a, inv_a, v, gp);
  }
  return v;
}

__attribute__((target("avx2"))) double unordered(const PairList<2>& pl, const Grad& x, double a, Grad& grad) {
  grad.assign(x.size(), Vec<2>::Zero());
  const double inv_a = 1.0 / a, *xp = x.data()->data();
  double* gp = grad.data()->data();
  const std::size_t n = pl.size();
  __m256d vs = _mm256_setzero_pd();
  alignas(32) double gx[4], gy[4];
  std::size_t k = 0;
  const ListedPair<2>* q = pl.pairs.data();
  for (; k + 4 <= n; k += 4, q += 4) {
    const Lanes o = four_pairs(q, xp, a, inv_a);
    vs = _mm256_add_pd(vs, o.e);
    _mm256_store_pd(gx, _mm256_and_pd(_mm256_mul_pd(o.dvr, o.rx), o.keep));
    _mm256_store_pd(gy, _mm256_and_pd(_mm256_mul_pd(o.dvr, o.ry), o.keep));
    for (int l = 0; l < 4; ++l) {
      if (q[l].i == q[l].j) continue;
      gp[2 * q[l].j] += gx[l], gp[2 * q[l].j + 1] += gy[l];
      gp[2 * q[l].i] -= gx[l], gp[2 * q[l].i + 1] -= gy[l];
    }
  }
  alignas(32) double t[4];
  _mm256_store_pd(t, vs);
  double v = (t[0] + t[1]) + (t[2] + t[3]);
  for (; k < n; ++k, ++q) {
    one_pair(*q, x, a, inv_a, v, gp);
  }
  return v;
}

using bench::median;
template <class F>
double ns_per_call(F&& f) {
  constexpr int kReps = 200000;
  double sink = 0.0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int r = 0; r < kReps; ++r) sink += f();
  const double ns = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
  if (sink == -1.0) std::puts("");  // keeps the calls
  return ns / kReps;
}
}  // namespace

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 20;
  std::vector<int> ns;
  for (int k = 2; k < argc; ++k) ns.push_back(std::atoi(argv[k]));
  if (ns.empty()) ns = {6, 16, 32};
  if (seeds < 1 || std::any_of(ns.begin(), ns.end(), [](int N) { return !is_valid_particle_count(N); })) {
    std::fprintf(stderr, "usage: bench_pair_sums [seeds >= 1] [N (even, >= 2) ...]\n");
    return 2;
  }
  if (!__builtin_cpu_supports("avx2")) {
    std::fprintf(stderr, "bench_pair_sums: this CPU has no AVX2\n");
    return 2;
  }
  std::printf("%4s %6s %7s %10s %10s %10s %10s   %s\n", "N", "seeds", "pairs", "scalar ns", "ordered",
              "incidence", "unordered", "ratios to scalar; bits");
  bool all_same = true;
  for (int N : ns) {
    std::vector<double> t[4], npairs;
    int same = 0;
    for (int s = 0; s < seeds; ++s) {
      const auto r = protocol1<2>(N, 0.1, static_cast<std::uint64_t>(s), Protocol1Params{});
      const Configuration<2>& c = r.fire_packing;
      PairList<2> pl;
      pl.build(c.cell(), c.x, c.shat, c.a, Protocol1Params{}.skin * small_diameter(c));
      Grad g0, g1, g2, g3;
      const double v0 = energy_gradient_scalar<2, HarmonicPair>(pl, c.x, c.a, &g0),
                   v1 = ordered(pl, c.x, c.a, g1), v2 = energy_gradient_harmonic2_avx2(pl, c.x, c.a, &g2);
      same += v0 == v1 && v0 == v2 && g0 == g1 && g0 == g2;
      npairs.push_back(static_cast<double>(pl.size()));
      t[0].push_back(ns_per_call([&] { return energy_gradient_scalar<2, HarmonicPair>(pl, c.x, c.a, &g0); }));
      t[1].push_back(ns_per_call([&] { return ordered(pl, c.x, c.a, g1); }));
      t[2].push_back(ns_per_call([&] { return energy_gradient_harmonic2_avx2(pl, c.x, c.a, &g2); }));
      t[3].push_back(ns_per_call([&] { return unordered(pl, c.x, c.a, g3); }));
    }
    const double m0 = median(t[0]), m1 = median(t[1]), m2 = median(t[2]), m3 = median(t[3]);
    std::printf("%4d %6d %7.0f %10.1f %10.1f %10.1f %10.1f   %.2fx %.2fx %.2fx; exact ones %d/%d same\n", N,
                seeds, median(npairs), m0, m1, m2, m3, m0 / m1, m0 / m2, m0 / m3, same, seeds);
    all_same = all_same && same == seeds;
  }
  return all_same ? 0 : 1;
}
#else
int main() {
  std::fprintf(stderr, "bench_pair_sums: x86-64 with GCC or Clang only\n");
  return 2;
}
#endif
