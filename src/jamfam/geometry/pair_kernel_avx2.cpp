// The 2D harmonic energy / gradient with the per-pair arithmetic four pairs per instruction
// (AVX2), bit-identical to energy_gradient_scalar (pair_loops.hpp says why; tests/test_model.cpp
// checks the bits), and the process-wide kernel choice.
#include <atomic>
#include <cmath>
#include <string>

#include "jamfam/base/errors.hpp"
#include "jamfam/geometry/pair_loops.hpp"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define JAMFAM_HAVE_AVX2_KERNEL 1
#endif

namespace jamfam {

namespace {
bool cpu_has_avx2() {
#ifdef JAMFAM_HAVE_AVX2_KERNEL
  __builtin_cpu_init();  // may run during static initialisation, before the runtime's own init
  return __builtin_cpu_supports("avx2");
#else
  return false;
#endif
}
std::atomic<int>& kernel_choice() {
  static std::atomic<int> k{static_cast<int>(cpu_has_avx2() ? PairKernel::Avx2 : PairKernel::Scalar)};
  return k;
}
}  // namespace

std::string to_string(PairKernel k) { return k == PairKernel::Avx2 ? "avx2" : "scalar"; }
bool pair_kernel_available(PairKernel k) { return k == PairKernel::Scalar || cpu_has_avx2(); }
PairKernel pair_kernel() { return static_cast<PairKernel>(kernel_choice().load(std::memory_order_relaxed)); }
void use_pair_kernel(PairKernel k) {
  if (!pair_kernel_available(k))
    throw InvalidArgument("pair kernel '" + to_string(k) + "' is not available on this CPU (no AVX2)");
  kernel_choice().store(static_cast<int>(k), std::memory_order_relaxed);
}

#ifdef JAMFAM_HAVE_AVX2_KERNEL
namespace {
// Four 2-vectors at p0..p3 as (x0, x1, x2, x3) and (y0, y1, y2, y3): loaded as (x0, y0, x2, y2)
// and (x1, y1, x3, y3), then interleaved.
__attribute__((target("avx2"))) inline void split(const double* p0, const double* p1, const double* p2,
                                                  const double* p3, __m256d& vx, __m256d& vy) {
  const __m256d e = _mm256_set_m128d(_mm_loadu_pd(p2), _mm_loadu_pd(p0));
  const __m256d o = _mm256_set_m128d(_mm_loadu_pd(p3), _mm_loadu_pd(p1));
  vx = _mm256_unpacklo_pd(e, o);
  vy = _mm256_unpackhi_pd(e, o);
}
}  // namespace

// target("avx2") only: no FMA, so no multiply-add can be contracted and every operation below
// rounds as its scalar twin does (IEEE add, sub, mul, div, sqrt are correctly rounded per lane).
__attribute__((target("avx2"))) double energy_gradient_harmonic2_avx2(const PairList<2>& pl,
                                                                      const std::vector<Vec<2>>& x, double a,
                                                                      std::vector<Vec<2>>* grad) {
  // Checked here too: a stale index would read out of bounds (two compares per call).
  if (!avx2_kernel_applies(pl, x))
    throw InvalidArgument("AVX2 pair kernel: the pair list's incidence index is stale (" +
                          std::to_string(pl.indexed_pairs) + " indexed, " + std::to_string(pl.size()) +
                          " pairs) or x has " + std::to_string(x.size()) + " particles, the list " +
                          std::to_string(pl.x_built.size()));
  const std::size_t n = pl.size(), N = x.size();
  // Two passes. 1: each pair's force F_k = (dV/dr)/r r_k (+0.0 for a pair that does not
  // overlap) into [F | -F | 0], and V summed in pair order. 2: each
  // particle's gradient summed over its pairs in pair order through the incidence index. The
  // scalar loop's grad[p] is exactly that sequence of additions (the updates of other particles
  // in between do not touch it), so the bits are the same; a skipped pair adds +0.0, which
  // leaves any sum unchanged (V and the gradient start at +0.0 and cannot become -0.0 by
  // adding or subtracting in round to nearest). Pass 2 has no read-modify-write chain through
  // memory, the scalar loop's critical path (bench/bench_pair_sums.cpp).
  thread_local std::vector<double> forces;  // per thread: a PairList is used by one thread
  forces.resize(4 * n + 2);
  double* F = forces.data();
  double* NF = F + 2 * n;
  const double inv_a = 1.0 / a, *xp = x.data()->data();
  const __m256d va = _mm256_set1_pd(a), vinv_a = _mm256_set1_pd(inv_a);
  const __m256d one = _mm256_set1_pd(1.0), half = _mm256_set1_pd(0.5), sign = _mm256_set1_pd(-0.0);
  double v = 0.0;
  alignas(32) double vv[4];
  std::size_t k = 0;
  const ListedPair<2>* q = pl.pairs.data();
  for (; k + 4 <= n; k += 4, q += 4) {
    __m256d xix, xiy, xjx, xjy, sx, sy;
    split(xp + 2 * q[0].i, xp + 2 * q[1].i, xp + 2 * q[2].i, xp + 2 * q[3].i, xix, xiy);
    split(xp + 2 * q[0].j, xp + 2 * q[1].j, xp + 2 * q[2].j, xp + 2 * q[3].j, xjx, xjy);
    split(q[0].shift.data(), q[1].shift.data(), q[2].shift.data(), q[3].shift.data(), sx, sy);
    const __m256d shat = _mm256_set_pd(q[3].shat_ij, q[2].shat_ij, q[1].shat_ij, q[0].shat_ij);
    const __m256d ishat =
        _mm256_set_pd(q[3].inv_shat_ij, q[2].inv_shat_ij, q[1].inv_shat_ij, q[0].inv_shat_ij);
    // r = (x_j - x_i) + shift and r2 = rx rx + ry ry, as the scalar loop (Eigen's squaredNorm).
    const __m256d rx = _mm256_add_pd(_mm256_sub_pd(xjx, xix), sx);
    const __m256d ry = _mm256_add_pd(_mm256_sub_pd(xjy, xiy), sy);
    const __m256d r2 = _mm256_add_pd(_mm256_mul_pd(rx, rx), _mm256_mul_pd(ry, ry));
    const __m256d sigma = _mm256_mul_pd(va, shat);
    // The scalar loop skips r2 >= sigma^2 (an ordered test: a NaN r2 is kept, and spreads).
    const __m256d keep = _mm256_cmp_pd(r2, _mm256_mul_pd(sigma, sigma), _CMP_NGE_UQ);
    // V = (0.5 xi) xi and (dV/dr)/r = ((-xi) (1/sigma)) / r: HarmonicPair::eval_inv's order.
    const __m256d rn = _mm256_sqrt_pd(r2);
    const __m256d inv_sigma = _mm256_mul_pd(vinv_a, ishat);
    const __m256d xi = _mm256_sub_pd(one, _mm256_mul_pd(rn, inv_sigma));
    const __m256d e = _mm256_and_pd(_mm256_mul_pd(_mm256_mul_pd(half, xi), xi), keep);
    const __m256d dvr = _mm256_div_pd(_mm256_mul_pd(_mm256_xor_pd(xi, sign), inv_sigma), rn);
    _mm256_store_pd(vv, e);
    v += vv[0], v += vv[1], v += vv[2], v += vv[3];  // in pair order
    if (!grad) continue;
    // (A self-image pair's F_k is never read: the incidence index leaves it out.)
    const __m256d gx = _mm256_and_pd(_mm256_mul_pd(dvr, rx), keep);
    const __m256d gy = _mm256_and_pd(_mm256_mul_pd(dvr, ry), keep);
    const __m256d lo = _mm256_unpacklo_pd(gx, gy), hi = _mm256_unpackhi_pd(gx, gy);  // pairs 0, 2 | 1, 3
    const __m256d nlo = _mm256_xor_pd(lo, sign), nhi = _mm256_xor_pd(hi, sign);
    // 128-bit stores, matching pass 2's 128-bit loads (store-to-load forwarding).
    _mm_storeu_pd(F + 2 * k, _mm256_castpd256_pd128(lo));
    _mm_storeu_pd(F + 2 * k + 2, _mm256_castpd256_pd128(hi));
    _mm_storeu_pd(F + 2 * k + 4, _mm256_extractf128_pd(lo, 1));
    _mm_storeu_pd(F + 2 * k + 6, _mm256_extractf128_pd(hi, 1));
    _mm_storeu_pd(NF + 2 * k, _mm256_castpd256_pd128(nlo));
    _mm_storeu_pd(NF + 2 * k + 2, _mm256_castpd256_pd128(nhi));
    _mm_storeu_pd(NF + 2 * k + 4, _mm256_extractf128_pd(nlo, 1));
    _mm_storeu_pd(NF + 2 * k + 6, _mm256_extractf128_pd(nhi, 1));
  }
  // The last n mod 4 pairs: the scalar loop's body.
  for (; k < n; ++k, ++q) {
    const Vec<2> r = x[q->j] - x[q->i] + q->shift;
    const double sigma = a * q->shat_ij, r2 = r.squaredNorm();
    Vec<2> g = Vec<2>::Zero();
    if (!(r2 >= sigma * sigma)) {
      const auto d = HarmonicPair::eval_inv(std::sqrt(r2), inv_a * q->inv_shat_ij);
      v += d.v;
      if (q->i != q->j) g = d.dv_over_r * r;
    }
    F[2 * k] = g[0], F[2 * k + 1] = g[1], NF[2 * k] = -g[0], NF[2 * k + 1] = -g[1];
  }
  if (!grad) return v;
  F[4 * n] = F[4 * n + 1] = 0.0;  // what the unused slots point at
  grad->resize(N);
  double* gp = grad->data()->data();
  const int K = pl.incidence_k;
  const int* slot = pl.incidence.data();
  // Two particles per register: (gx_p, gy_p, gx_p+1, gy_p+1).
  for (std::size_t p = 0; p < N; p += 2, slot += 2 * K) {
    __m256d acc = _mm256_setzero_pd();
    for (int s = 0; s < K; ++s)
      acc = _mm256_add_pd(acc, _mm256_set_m128d(_mm_loadu_pd(F + slot[K + s]), _mm_loadu_pd(F + slot[s])));
    if (p + 1 < N)
      _mm256_storeu_pd(gp + 2 * p, acc);
    else
      _mm_storeu_pd(gp + 2 * p, _mm256_castpd256_pd128(acc));
  }
  return v;
}
#else
double energy_gradient_harmonic2_avx2(const PairList<2>&, const std::vector<Vec<2>>&, double,
                                      std::vector<Vec<2>>*) {
  throw InvalidArgument("pair kernel 'avx2' is not compiled into this build");
}
#endif

}  // namespace jamfam
