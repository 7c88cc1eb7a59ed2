// Issue 19's candidate "more packings per instruction", measured before it is built: B seeds
// run protocol 1's compression ramp in lockstep, one seed per lane, each keeping its own
// trajectory bit for bit (results/bench/protocol1_sensitivity.txt: at N = 32 a round-off change
// moves ~5% of seeds to another packing, so only a bit-exact batch can keep today's packings).
//
// The ramp only (no bisection, no Newton: those are per-seed scalar work either way): from the
// seed's random start at phi0, minimise, then T times grow the diameters by dphi0 and
// FIRE-minimise. Reference: jamfam's fire_minimise with the protocol's pair-list energy, one
// seed after another. Lockstep: the same FIRE 2.0 rules written lane-innermost over a
// structure of arrays x[(p D + c) B + l], with the pair loop interleaved over the lanes' own
// pair lists; a lane whose minimisation ends starts its next compression step at once. Checks
// that every seed's final positions and iteration counts are identical, and times both.
//
// With "avx2" (B = 4 only), the lane loop of the pair loop is explicit AVX2, one seed per lane.
//
// usage: bench_lockstep N B SEEDS STEPS [avx2]   (e.g. 32 8 64 300: phi 0.4 -> 0.7, below jamming)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define JAMFAM_LOCKSTEP_AVX2 1
#endif

#include "jamfam/geometry/model.hpp"
#include "jamfam/protocols/protocol.hpp"
#include "jamfam/solvers/fire.hpp"
#include "jamfam/solvers/settle.hpp"

using namespace jamfam;

namespace {
constexpr int D = 2;

struct RampResult {
  std::vector<Vec<D>> x;
  long iterations = 0;
};

// The reference: what protocol1_from does on its ramp.
RampResult ramp_scalar(Configuration<D> cfg, const Protocol1Params& p, int steps) {
  double phi = p.phi0;
  cfg.a = scale_for_phi(D, cfg.shat, phi, cfg.L);
  PairList<D> pl;
  const Cell<D> cell = cfg.cell();
  const double skin = p.skin * small_diameter(cfg);
  EnergyFn<D> fn = [&](const std::vector<Vec<D>>& x, std::vector<Vec<D>>* g) {
    if (pl.stale(x, cfg.a)) pl.build(cell, x, cfg.shat, cfg.a, skin);
    return energy_gradient(pl, x, cfg.a, g);
  };
  RampResult out;
  for (int s = 0; s <= steps; ++s) {
    if (s > 0) phi += p.dphi0, cfg.a = scale_for_phi(D, cfg.shat, phi, cfg.L);
    auto r = fire_minimise<D>(cfg.x, fn, p.fire, small_diameter(cfg));
    out.iterations += r.iterations;
    cfg.x = std::move(r.x);
  }
  out.x = cfg.x;
  return out;
}

// kB lanes in lockstep. Per lane: its configuration's constants, pair list, FIRE scalars and
// ramp position; per particle and lane: x, v, f in lane-innermost arrays [(q D + c) kB + l].
// Element-wise updates of lanes outside a mask use coefficients that leave them exactly as they
// are (x + 0 v == x, 1 v + 0 f == v), so the loops have no branches.
template <int kB>
struct Lockstep {
  int N;
  const Protocol1Params& p;
  int steps;
  std::vector<Configuration<D>> cfg;  // shat, L, gamma, a per lane (x lives in the arrays)
  std::vector<PairList<D>> pl;
  std::vector<Cell<D>> cell;
  std::vector<double> x, v, f, xb;
  double energy[kB], fmax[kB], f2[kB], power[kB], v2[kB], dt[kB], alpha[kB], t0[kB], skin[kB], phi[kB];
  double a[kB], inv_a[kB];
  int npos[kB], step[kB];
  long it_min[kB], it_total[kB];
  bool active[kB];
  std::vector<std::vector<Vec<D>>> xs;  // scratch for list rebuilds
  // The lanes' pair lists as padded columns [k kB + l].
  std::vector<int> pi, pj;
  std::vector<double> psx, psy, pshat, pinv;
  std::size_t npairs = 0;

  double& X(int q, int c, int l) { return x[(static_cast<std::size_t>(q) * D + c) * kB + l]; }
  std::size_t at(int q, int c, int l) const { return (static_cast<std::size_t>(q) * D + c) * kB + l; }

  Lockstep(std::vector<Configuration<D>> c, const Protocol1Params& pp, int st)
      : N(c[0].N()), p(pp), steps(st), cfg(std::move(c)) {
    pl.resize(kB), xs.resize(kB);
    const std::size_t n = static_cast<std::size_t>(N) * D * kB;
    x.assign(n, 0), v.assign(n, 0), f.assign(n, 0), xb.assign(n, 0);
    for (int l = 0; l < kB; ++l) {
      cell.push_back(cfg[l].cell());
      phi[l] = p.phi0;
      set_a(l);
      skin[l] = p.skin * small_diameter(cfg[l]);
      npos[l] = step[l] = 0, it_min[l] = it_total[l] = 0, active[l] = true;
      energy[l] = fmax[l] = f2[l] = power[l] = v2[l] = dt[l] = alpha[l] = 0.0;
      for (int q = 0; q < N; ++q)
        for (int k = 0; k < D; ++k) X(q, k, l) = cfg[l].x[q][k];
    }
  }
  void set_a(int l) {
    cfg[l].a = scale_for_phi(D, cfg[l].shat, phi[l], cfg[l].L);
    a[l] = cfg[l].a, inv_a[l] = 1.0 / a[l];
  }

  // Re-pack the column of a lane whose list was rebuilt (all columns when the longest list no
  // longer fits: the columns then get 25% headroom).
  std::vector<char> stale_col = std::vector<char>(kB, 1);
  std::size_t cap = 0;
  void pack() {
    std::size_t kmax = 0;
    for (int l = 0; l < kB; ++l) kmax = std::max(kmax, pl[l].pairs.size());
    if (kmax > cap) {
      cap = kmax + kmax / 4;
      std::fill(stale_col.begin(), stale_col.end(), 1);
      const std::size_t n = cap * kB;
      pi.assign(n, 0), pj.assign(n, 0), psx.assign(n, 1e3), psy.assign(n, 0.0), pshat.assign(n, 1.0),
          pinv.assign(n, 1.0);
    }
    for (int l = 0; l < kB; ++l) {
      if (!stale_col[l]) continue;
      stale_col[l] = 0;
      for (std::size_t k = 0; k < cap; ++k) {
        const std::size_t c = k * kB + l;
        if (k < pl[l].pairs.size()) {
          const auto& pp = pl[l].pairs[k];
          pi[c] = pp.i, pj[c] = pp.j, psx[c] = pp.shift[0], psy[c] = pp.shift[1], pshat[c] = pp.shat_ij,
          pinv[c] = pp.inv_shat_ij;
        } else {  // a pair far apart: adds exact zeros
          pi[c] = 0, pj[c] = 0, psx[c] = 1e3, psy[c] = 0.0, pshat[c] = 1.0, pinv[c] = 1.0;
        }
      }
    }
    npairs = kmax;
  }

  // Forces (-grad V) and the sums of every lane, as eval_forces + the protocol's energy (a lane
  // that has finished is evaluated too and ignored).
  void eval() {
    for (int l = 0; l < kB; ++l) {
      if (!active[l]) continue;
      double d2 = 0.0;  // PairList::stale's test on this lane's positions
      for (int q = 0; q < N; ++q) {
        double s = 0.0;
        for (int k = 0; k < D; ++k) {
          const double d = x[at(q, k, l)] - xb[at(q, k, l)];
          s += d * d;
        }
        d2 = std::max(d2, s);
      }
      auto& L = pl[l];
      if (L.x_built.empty() || 2.0 * std::sqrt(d2) + std::max(0.0, a[l] - L.a_built) * L.shat_max >= L.skin) {
        xs[l].resize(N);
        for (int q = 0; q < N; ++q)
          for (int k = 0; k < D; ++k) xs[l][q][k] = X(q, k, l);
        L.build(cell[l], xs[l], cfg[l].shat, a[l], skin[l]);
        for (int q = 0; q < N; ++q)
          for (int k = 0; k < D; ++k) xb[at(q, k, l)] = X(q, k, l);
        stale_col[l] = 1;
      }
    }
    std::fill(f.begin(), f.end(), 0.0);
    // The pair loops, interleaved over lanes: pair k of every lane (columns padded with a pair
    // far apart, which adds exact zeros; lanes not in the mask are masked the same way).
    pack();
    double vsum[kB] = {};
    const std::size_t kmax = npairs;
    bool summed = false;
#ifdef JAMFAM_LOCKSTEP_AVX2
    if constexpr (kB == 4)
      if (use_avx2) pairs_avx2(vsum), summed = true;
#endif
    for (std::size_t k = 0; !summed && k < kmax; ++k) {
      const std::size_t c = k * kB;
      for (int l = 0; l < kB; ++l) {
        const std::size_t oi = static_cast<std::size_t>(pi[c + l]) * D * kB + l;
        const std::size_t oj = static_cast<std::size_t>(pj[c + l]) * D * kB + l;
        const double rx = x[oj] - x[oi] + psx[c + l], ry = x[oj + kB] - x[oi + kB] + psy[c + l];
        const double sigma = a[l] * pshat[c + l];
        const double r2 = rx * rx + ry * ry;
        const bool touch = r2 < sigma * sigma;
        const double rn = std::sqrt(r2);
        const auto d = HarmonicPair::eval_inv(rn, inv_a[l] * pinv[c + l]);
        vsum[l] += touch ? d.v : 0.0;
        const double w = touch && pi[c + l] != pj[c + l] ? d.dv_over_r : 0.0;
        const double gx = w * rx, gy = w * ry;  // dV/dx_j
        f[oj] += gx, f[oj + kB] += gy;          // grad first, negated below
        f[oi] -= gx, f[oi + kB] -= gy;
      }
    }
    // Negate and sum, lane-innermost (each lane's sums in particle order, as eval_forces).
    double m[kB] = {}, s2[kB] = {}, pw[kB] = {}, vv[kB] = {};
    for (int q = 0; q < N; ++q) {
      const std::size_t o0 = static_cast<std::size_t>(q) * D * kB, o1 = o0 + kB;
      for (int l = 0; l < kB; ++l) {
        const double g0 = -f[o0 + l], g1 = -f[o1 + l];
        f[o0 + l] = g0, f[o1 + l] = g1;
        const double gg = g0 * g0 + g1 * g1;
        m[l] = std::max(m[l], gg);
        s2[l] += gg;
        pw[l] += g0 * v[o0 + l] + g1 * v[o1 + l];
        vv[l] += v[o0 + l] * v[o0 + l] + v[o1 + l] * v[o1 + l];
      }
    }
    for (int l = 0; l < kB; ++l)
      energy[l] = vsum[l], fmax[l] = std::sqrt(m[l]), f2[l] = s2[l], power[l] = pw[l], v2[l] = vv[l];
  }

#ifdef JAMFAM_LOCKSTEP_AVX2
  bool use_avx2 = false;
  // The lane loop of eval()'s pair loop in AVX2 for kB = 4 (one lane per seed, four seeds per
  // instruction): the same operations in the same order per lane, no FMA (target avx2 only), so
  // every lane's bits are its scalar twin's; the scatter into f stays scalar (no AVX2 scatter),
  // lane by lane in the scalar loop's order.
  __attribute__((target("avx2"))) void pairs_avx2(double* vsum) {
    static_assert(D == 2);
    const __m256d va = _mm256_loadu_pd(a), vinv_a = _mm256_loadu_pd(inv_a);
    const __m256d one = _mm256_set1_pd(1.0), half = _mm256_set1_pd(0.5), sign = _mm256_set1_pd(-0.0);
    const __m128i lane = _mm_set_epi32(3, 2, 1, 0);
    __m256d vs = _mm256_setzero_pd();
    const double* xp = x.data();
    double* fp = f.data();
    alignas(32) double gx[4], gy[4];
    alignas(16) int oi[4], oj[4];
    for (std::size_t k = 0; k < npairs; ++k) {
      const std::size_t c = k * kB;
      const __m128i I = _mm_loadu_si128(reinterpret_cast<const __m128i*>(pi.data() + c));
      const __m128i J = _mm_loadu_si128(reinterpret_cast<const __m128i*>(pj.data() + c));
      // x[(q D + c) kB + l]: component 0 of particle q in lane l at q * 8 + l, component 1 at + 4.
      const __m128i Oi = _mm_add_epi32(_mm_slli_epi32(I, 3), lane),
                    Oj = _mm_add_epi32(_mm_slli_epi32(J, 3), lane);
      _mm_store_si128(reinterpret_cast<__m128i*>(oi), Oi);
      _mm_store_si128(reinterpret_cast<__m128i*>(oj), Oj);
      // Four scalar loads per vector: cheaper than vgatherdpd here (measured).
      const __m256d xix = _mm256_set_pd(xp[oi[3]], xp[oi[2]], xp[oi[1]], xp[oi[0]]);
      const __m256d xiy = _mm256_set_pd(xp[oi[3] + kB], xp[oi[2] + kB], xp[oi[1] + kB], xp[oi[0] + kB]);
      const __m256d xjx = _mm256_set_pd(xp[oj[3]], xp[oj[2]], xp[oj[1]], xp[oj[0]]);
      const __m256d xjy = _mm256_set_pd(xp[oj[3] + kB], xp[oj[2] + kB], xp[oj[1] + kB], xp[oj[0] + kB]);
      const __m256d rx = _mm256_add_pd(_mm256_sub_pd(xjx, xix), _mm256_loadu_pd(psx.data() + c));
      const __m256d ry = _mm256_add_pd(_mm256_sub_pd(xjy, xiy), _mm256_loadu_pd(psy.data() + c));
      const __m256d sigma = _mm256_mul_pd(va, _mm256_loadu_pd(pshat.data() + c));
      const __m256d r2 = _mm256_add_pd(_mm256_mul_pd(rx, rx), _mm256_mul_pd(ry, ry));
      const __m256d touch = _mm256_cmp_pd(r2, _mm256_mul_pd(sigma, sigma), _CMP_LT_OQ);
      const __m256d rn = _mm256_sqrt_pd(r2);
      const __m256d inv_sigma = _mm256_mul_pd(vinv_a, _mm256_loadu_pd(pinv.data() + c));
      const __m256d xi = _mm256_sub_pd(one, _mm256_mul_pd(rn, inv_sigma));
      const __m256d e = _mm256_mul_pd(_mm256_mul_pd(half, xi), xi);
      const __m256d dvr = _mm256_div_pd(_mm256_mul_pd(_mm256_xor_pd(xi, sign), inv_sigma), rn);
      vs = _mm256_add_pd(vs, _mm256_and_pd(e, touch));
      const __m256d other = _mm256_castsi256_pd(
          _mm256_cvtepi32_epi64(_mm_xor_si128(_mm_cmpeq_epi32(I, J), _mm_set1_epi32(-1))));
      const __m256d w = _mm256_and_pd(dvr, _mm256_and_pd(touch, other));
      _mm256_store_pd(gx, _mm256_mul_pd(w, rx));
      _mm256_store_pd(gy, _mm256_mul_pd(w, ry));
      for (int l = 0; l < 4; ++l) {
        fp[oj[l]] += gx[l], fp[oj[l] + kB] += gy[l];
        fp[oi[l]] -= gx[l], fp[oi[l] + kB] -= gy[l];
      }
    }
    _mm256_storeu_pd(vsum, vs);
  }
#endif

  void start_minimisation(int l) {
    for (int q = 0; q < N; ++q)
      for (int k = 0; k < D; ++k) v[at(q, k, l)] = 0.0;
    t0[l] = small_diameter(cfg[l]);  // at the current diameters, as protocol1_from passes it
    dt[l] = p.fire.dt_start * t0[l], alpha[l] = p.fire.alpha_start, npos[l] = 0, it_min[l] = 0;
  }
  // fire_minimise's tests, in its order; true when lane l's minimisation is over.
  bool finished(int l) {
    const double n = N;
    if (energy[l] / n <= p.fire.energy_floor) return true;
    const double vpn = energy[l] / n;
    if (fmax[l] <= std::max(p.fire.f_tol, p.fire.f_tol_rel * std::sqrt(vpn) / t0[l])) {
      double kin = 0.0;
      for (int q = 0; q < N; ++q)
        for (int k = 0; k < D; ++k) {
          const double vk = v[at(q, k, l)];
          kin += 0.5 * (vk * vk);
        }
      if (kin / n <= std::max(p.fire.k_tol, p.fire.k_tol_rel * vpn)) return true;
    }
    return it_min[l] >= p.fire.max_iterations;
  }

  // One evaluation per round for all lanes. A lane's round is one of: its minimisation's first
  // evaluation (after a compression step), FIRE 2.0's half step back on an uphill step (the
  // evaluation fire_step makes inside the step), or the velocity and position update; each lane
  // thus does fire_minimise's operations in fire_minimise's order.
  enum Phase : char { Start, Decide, AfterBack };
  void run() {
    Phase phase[kB];
    for (int l = 0; l < kB; ++l) start_minimisation(l), phase[l] = Start;
    for (;;) {
      // The updates of this round: per lane, back[l] != 0 undoes half the last move and stops
      // (v = 0); h[l] = 1 makes the velocity and position update (0: this lane holds still).
      double h[kB], back[kB], keep[kB], mix[kB];
      bool stop[kB];
      for (int l = 0; l < kB; ++l) {
        h[l] = 0.0, back[l] = 0.0, stop[l] = false;
        if (!active[l] || phase[l] == Start) continue;
        if (phase[l] == AfterBack) {
          h[l] = 1.0, phase[l] = Decide;
          continue;
        }
        if (v2[l] == 0.0) {
        } else if (power[l] > 0.0) {
          if (++npos[l] > p.fire.n_delay) {
            dt[l] = std::min(dt[l] * p.fire.f_inc, p.fire.dt_max * t0[l]);
            alpha[l] *= p.fire.f_alpha;
          }
        } else {
          npos[l] = 0;
          dt[l] = std::max(dt[l] * p.fire.f_dec, p.fire.dt_min * t0[l]);
          alpha[l] = p.fire.alpha_start;
          back[l] = 0.5 * dt[l], stop[l] = true, phase[l] = AfterBack;
          continue;
        }
        h[l] = 1.0;
      }
      bool any_back = false;
      for (int l = 0; l < kB; ++l) any_back = any_back || stop[l];
      if (any_back)
        for (int q = 0; q < N * D; ++q) {
          const std::size_t o = static_cast<std::size_t>(q) * kB;
          for (int l = 0; l < kB; ++l) {
            x[o + l] -= back[l] * v[o + l];
            v[o + l] = stop[l] ? 0.0 : v[o + l];
          }
        }
      double hdt[kB], vn2[kB] = {};
      for (int l = 0; l < kB; ++l) hdt[l] = h[l] * dt[l];
      for (int q = 0; q < N; ++q) {
        const std::size_t o0 = static_cast<std::size_t>(q) * D * kB, o1 = o0 + kB;
        for (int l = 0; l < kB; ++l) {
          v[o0 + l] += hdt[l] * f[o0 + l];
          v[o1 + l] += hdt[l] * f[o1 + l];
          vn2[l] += v[o0 + l] * v[o0 + l] + v[o1 + l] * v[o1 + l];
        }
      }
      for (int l = 0; l < kB; ++l) {
        const bool go = h[l] != 0.0 && f2[l] > 0.0;
        mix[l] = go ? alpha[l] * std::sqrt(vn2[l] / f2[l]) : 0.0;
        keep[l] = go ? 1.0 - alpha[l] : 1.0;
      }
      for (int q = 0; q < N * D; ++q) {
        const std::size_t o = static_cast<std::size_t>(q) * kB;
        for (int l = 0; l < kB; ++l) {
          v[o + l] = keep[l] * v[o + l] + mix[l] * f[o + l];
          x[o + l] += hdt[l] * v[o + l];
        }
      }
      eval();
      // After a full step (or a first evaluation): fire_minimise's tests; a lane that is done
      // makes its next compression step, whose first evaluation is the next round's.
      bool live = false;
      for (int l = 0; l < kB; ++l) {
        if (!active[l] || phase[l] == AfterBack) {
          live = live || active[l];
          continue;
        }
        if (phase[l] != Start) ++it_min[l];
        phase[l] = Decide;
        if (finished(l)) {
          it_total[l] += it_min[l];
          if (step[l] == steps) {
            active[l] = false;
            continue;
          }
          ++step[l];
          phi[l] += p.dphi0;
          set_a(l);
          start_minimisation(l);
          phase[l] = Start;
        }
        live = true;
      }
      if (!live) return;
    }
  }
};

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

template <int B>
void bench(int N, int S, int T, bool avx2) {
  const Protocol1Params p;
  std::vector<Configuration<D>> starts;
  for (int s = 0; s < S; ++s) starts.push_back(random_configuration<D>(N, 0.1, p.phi0, s));
  std::vector<RampResult> ref(S);
  std::vector<double> ta, tb;
  int same = 0;
  long its = 0;
  for (int rep = 0; rep < 5; ++rep) {
    const double t_a = now();
    for (int s = 0; s < S; ++s) ref[s] = ramp_scalar(starts[s], p, T);
    const double t_b = now();
    same = 0, its = 0;
    for (int g = 0; g < S; g += B) {
      Lockstep<B> ls({starts.begin() + g, starts.begin() + g + B}, p, T);
#ifdef JAMFAM_LOCKSTEP_AVX2
      ls.use_avx2 = avx2;
#endif
      ls.run();
      for (int l = 0; l < B; ++l) {
        bool eq = ls.it_total[l] == ref[g + l].iterations;
        for (int q = 0; q < N && eq; ++q)
          for (int k = 0; k < D; ++k) eq = eq && ls.X(q, k, l) == ref[g + l].x[q][k];
        same += eq;
        its += ls.it_total[l];
      }
    }
    ta.push_back(t_b - t_a), tb.push_back(now() - t_b);
  }
  std::sort(ta.begin(), ta.end()), std::sort(tb.begin(), tb.end());
  const double ma = ta[ta.size() / 2], mb = tb[tb.size() / 2];
  std::printf(
      "N = %d, B = %d%s, %d seeds x %d steps: reference %.3f ms/seed, lockstep %.3f ms/seed (medians of 5) = "
      "%.2fx; %d/%d seeds bit-identical; %.0f FIRE iterations/seed\n",
      N, B, avx2 ? " (AVX2 pair loop)" : "", S, T, 1e3 * ma / S, 1e3 * mb / S, ma / mb, same, S,
      static_cast<double>(its) / S);
}

int main(int argc, char** argv) {
  const bool avx2 = argc == 6 && std::string(argv[5]) == "avx2";
  if (argc != 5 && !avx2) {
    std::fprintf(stderr, "usage: bench_lockstep N B SEEDS STEPS [avx2]\n");
    return 2;
  }
  const int N = std::atoi(argv[1]), B = std::atoi(argv[2]), S = std::atoi(argv[3]), T = std::atoi(argv[4]);
  if (N < 2 || (B != 1 && B != 2 && B != 4 && B != 8) || S < B || S % B || T < 1) {
    std::fprintf(stderr,
                 "bench_lockstep: need N >= 2, B in {1, 2, 4, 8}, SEEDS a multiple of B, STEPS >= 1\n");
    return 2;
  }
#ifdef JAMFAM_LOCKSTEP_AVX2
  if (avx2 && (B != 4 || !__builtin_cpu_supports("avx2"))) {
    std::fprintf(stderr, "bench_lockstep: avx2 needs B = 4 and a CPU with AVX2\n");
    return 2;
  }
#else
  if (avx2) {
    std::fprintf(stderr, "bench_lockstep: avx2 is not compiled in (x86-64 with GCC or Clang only)\n");
    return 2;
  }
#endif
  if (B == 1) bench<1>(N, S, T, avx2);
  if (B == 2) bench<2>(N, S, T, avx2);
  if (B == 4) bench<4>(N, S, T, avx2);
  if (B == 8) bench<8>(N, S, T, avx2);
  return 0;
}
